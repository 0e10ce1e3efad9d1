"""The options of an identification, declared once: :class:`IdentifyOptions` and :class:`ReadOptions`.

Each option is a field of a frozen dataclass with its constraint beside it (scikit-learn's
``_parameter_constraints``, kept here in the field's metadata), and every field is checked against
its constraint once, when the object is made (``__post_init__``): a value of the wrong type is a
``TypeError``, a value out of range an :class:`~hardpoints.errors.OptionError` whose message starts
with the option's name (``noise_mm = -1.0: must be at least 0 mm``). :func:`hardpoints.identify`,
:func:`hardpoints.batch.run_batch`, ``hardpoints identify`` and ``hardpoints batch`` all build these
objects; none of them checks an option itself.

Adding an option to identify: a field of :class:`IdentifyOptions` (its default and its constraint),
a keyword of :func:`hardpoints.identify` (its signature, its docstring, the line that builds the
options), and one entry of ``IDENTIFY_FLAGS`` in ``cli.py`` (its command-line declaration); ``hardpoints
batch`` and :func:`~hardpoints.batch.run_batch` take it from there (``docs/design.md``, "Options:
declared once").
"""

from __future__ import annotations

import numbers
import operator
import os
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

import numpy as np

from ._checks import check_count, check_real, check_seed
from .errors import OptionError
from .io import STREAM_FORMATS
from .joints import SOLVERS
from .measurement import MAX_NOISE_MM
from .noise import NoiseModel
from .result import ESTIMATORS, UNCERTAINTY_METHODS

__all__ = [
    "IdentifyOptions",
    "ReadOptions",
    "UNKNOWN_LABELS",
    "check_option",
    "constraint",
]

#: What to do with C3D marker labels of no part (``unknown_labels=``).
UNKNOWN_LABELS = ("error", "ignore")


# ---------------------------------------------------------------------------------- constraints
class _Constraint(Protocol):
    def check(self, value: Any, name: str) -> Any:
        """``value`` converted (a NumPy scalar to a Python one), or an error naming ``name``."""
        ...


@dataclass(frozen=True)
class Real:
    """A number (of ``unit``), finite unless ``allow_inf``, in ``[minimum, maximum]``, above 0 if
    ``positive``; None too if ``optional``."""

    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False
    allow_inf: bool = False
    unit: str = "mm"
    optional: bool = False

    def check(self, value: Any, name: str) -> float | None:
        if value is None and self.optional:
            return None
        return check_real(
            value,
            name,
            minimum=self.minimum,
            maximum=self.maximum,
            positive=self.positive,
            allow_inf=self.allow_inf,
            unit=self.unit,
            error=OptionError,
        )


@dataclass(frozen=True)
class Count:
    """An integer (not a bool, not a float) of at least ``minimum``, none of ``refused`` (value, why);
    None too if ``optional``."""

    minimum: int = 0
    optional: bool = False
    refused: tuple[tuple[int, str], ...] = ()

    def check(self, value: Any, name: str) -> int | None:
        if value is None and self.optional:
            return None
        count = check_count(value, name, minimum=self.minimum, error=OptionError)
        why = dict(self.refused).get(count)
        if why is not None:
            raise OptionError(f"{name} = {count}: {why}")
        return count


@dataclass(frozen=True)
class Seed:
    """A random seed: None, or an integer from 0 to 2**128 - 1 (what NumPy's generators take)."""

    minimum: int = 0

    def check(self, value: Any, name: str) -> int | None:
        return check_seed(value, name, error=OptionError)


@dataclass(frozen=True)
class OneOf:
    """One of ``choices`` (None too if ``optional``); ``hints`` say why a likely wrong value is not one."""

    choices: tuple[str, ...]
    optional: bool = False
    hints: tuple[tuple[str, str], ...] = ()

    def check(self, value: Any, name: str) -> str | None:
        if value is None and self.optional:
            return None
        if isinstance(value, str) and value in self.choices:
            return value
        hint = dict(self.hints).get(value.lower()) if isinstance(value, str) else None
        expected = (
            " or ".join(self.choices) if len(self.choices) == 2 else "one of " + ", ".join(self.choices)
        )
        raise OptionError(f"unknown {name} {value!r}: {hint + '; ' if hint else ''}expected {expected}")


@dataclass(frozen=True)
class Flag:
    """True or False (a NumPy bool too)."""

    def check(self, value: Any, name: str) -> bool:
        if isinstance(value, bool | np.bool_):
            return bool(value)
        raise TypeError(f"{name} must be True or False, got {type(value).__name__} {value!r}")


@dataclass(frozen=True)
class Label:
    """A load-case label: a str, or an integer (a C3D frame number) taken as its digits; or None."""

    def check(self, value: Any, name: str) -> str | None:
        if value is None or isinstance(value, str):
            return value
        if isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_):
            return str(operator.index(value))
        raise TypeError(f"{name} must be a load-case label (a str), got {type(value).__name__} {value!r}")


@dataclass(frozen=True)
class FilePath:
    """A path (str or path-like), or None."""

    def check(self, value: Any, name: str) -> Any:
        if value is None or isinstance(value, str | os.PathLike):
            return value
        raise TypeError(f"{name} must be a path, got {type(value).__name__} {value!r}")


@dataclass(frozen=True)
class FrameRange:
    """C3D frames ``(first, last)``, inclusive, either None (open), as given or as its text
    ``"A:B"``, ``"A:"`` or ``":B"``; None: every frame."""

    def check(self, value: Any, name: str) -> tuple[int | None, int | None] | None:
        if value is None:
            return None
        if isinstance(value, str):
            first, colon, last = value.partition(":")
            ends = [first.strip(), last.strip()]
            if (
                not colon
                or ends == ["", ""]
                or not all(e == "" or (e.isascii() and e.isdigit()) for e in ends)
            ):
                raise OptionError(f"{name} = {value!r}: expected frame numbers A:B, A: or :B, e.g. 1:500")
            a, b = (int(e) if e else None for e in ends)
        elif isinstance(value, tuple | list) and len(value) == 2:
            a, b = (None if v is None else check_count(v, name, error=OptionError) for v in value)
        else:
            raise OptionError(f"{name} = {value!r}: expected (first, last), either may be None, or 'A:B'")
        if a is not None and b is not None and a > b:
            raise OptionError(f"{name} = {value!r}: the first frame is after the last")
        return a, b


@dataclass(frozen=True)
class Noise:
    """A :class:`~hardpoints.noise.NoiseModel` (checked when it was made), or None."""

    def check(self, value: Any, name: str) -> NoiseModel | None:
        if value is None or isinstance(value, NoiseModel):
            return value
        raise TypeError(
            f"{name} must be a NoiseModel (hardpoints.noise: NoiseModel.per_axis, .per_mark, .cmm), got "
            f"{type(value).__name__} {value!r}; a scalar 1-sigma is noise_mm"
        )


def _option(default: Any, check: _Constraint) -> Any:
    """A field with its default and its constraint (read by ``_check_fields`` and the command line)."""
    return field(default=default, metadata={"constraint": check})


def _check_fields(options: Any) -> None:
    """Every field of ``options`` checked by its constraint and replaced by the converted value."""
    for item in fields(options):
        try:
            value = item.metadata["constraint"].check(getattr(options, item.name), item.name)
        except OptionError as error:
            error.option = item.name
            raise
        object.__setattr__(options, item.name, value)


def constraint(options: type, name: str) -> Any:
    """The constraint declared for the field ``name`` of ``options`` (a command line takes its ranges)."""
    for item in fields(options):
        if item.name == name:
            return item.metadata["constraint"]
    raise KeyError(f"{options.__name__} has no option {name!r}")


def check_option(options: type, name: str, value: object) -> Any:
    """``value`` checked as the field ``name`` of ``options`` checks it, converted: for a command with
    that option but not the whole object (``hardpoints fit --noise-mm``)."""
    try:
        return constraint(options, name).check(value, name)
    except OptionError as error:
        error.option = name
        raise


# ---------------------------------------------------------------------------------- the options
@dataclass(frozen=True)
class IdentifyOptions:
    """How :func:`hardpoints.identify` identifies the joints: every option, checked when made.

    Attributes
    ----------
    reference : str, optional
        Reference load case label (C3D: a frame number); None: the measurement's own (its first
        load case).
    solver : {"default", "paper"}
        Solver of the sphere-on-line joints (``spherical_translational``, ``strut``).
    noise_mm : float, optional
        Mark noise, 1-sigma per coordinate (mm), from 0 to :data:`~hardpoints.measurement.MAX_NOISE_MM`;
        None: estimated from the residuals of each part's rigid fits to its mean shape
        (:func:`~hardpoints.pipeline.estimate_noise`).
    noise_model : NoiseModel, optional
        The noise per instrument axis, per mark, or a CMM's length-dependent error
        (:mod:`hardpoints.noise`); not with ``noise_mm``.
    max_sigma_mm : float
        A joint whose first-order 1-sigma exceeds this along some direction (mm, greater than 0;
        ``inf``: never) is flagged as not determined.
    keep_outliers : bool
        Report marks that do not move rigidly with their part but keep them in the fits.
    uncertainty : {"first_order", "none"}
        ``"first_order"``: every joint's covariance, propagated from the mark noise; ``"none"``:
        skipped for throughput.
    estimator : {"maximum_likelihood", "closed_form"}
        ``"maximum_likelihood"`` (the default): each ideal joint by the joint-constrained maximum
        likelihood over every load case (:func:`hardpoints.likelihood.fit_joint`, started from
        the closed form; elastic joints and struts stay closed-form); ``"closed_form"``: the
        paper's closed form on relative motions fitted to the reference marks. ``monte_carlo``
        needs ``"closed_form"``, named: the Monte Carlo check re-runs the closed form, and the
        estimator is not switched behind the user's back (a check must not change what it checks).
    together : bool
        With the maximum likelihood: the ideal joints that form a tree (a connected group of parts
        with no loop of ideal joints, two joints or more) are solved together
        (:func:`hardpoints.likelihood.fit_mechanism`, started from the pairwise fits: each part's
        shape and per-load-case pose shared by every joint it carries; a joint not determined
        together but determined pairwise keeps its pairwise fit); False: each joint from its two
        parts alone (the pairwise fits).
    monte_carlo : int
        Noisy re-runs checking the uncertainty: 0 (none) or at least 2.
    seed : int, optional
        Seed of the Monte Carlo noise, 0 to 2**128 - 1.

    Raises
    ------
    OptionError
        A value out of its range; the message starts with the option's name.
    TypeError
        A value of the wrong type (a str for a number, a float for a count...).
    """

    reference: str | None = _option(None, Label())
    solver: str = _option("default", OneOf(SOLVERS))
    noise_mm: float | None = _option(None, Real(minimum=0.0, maximum=MAX_NOISE_MM, optional=True))
    noise_model: NoiseModel | None = _option(None, Noise())
    max_sigma_mm: float = _option(50.0, Real(positive=True, allow_inf=True))
    keep_outliers: bool = _option(False, Flag())
    uncertainty: str = _option("first_order", OneOf(UNCERTAINTY_METHODS))
    estimator: str = _option("maximum_likelihood", OneOf(ESTIMATORS))
    together: bool = _option(True, Flag())
    monte_carlo: int = _option(0, Count(refused=((1, "give 0 (no Monte Carlo check) or at least 2 draws"),)))
    seed: int | None = _option(None, Seed())

    def __post_init__(self) -> None:
        _check_fields(self)
        if self.noise_model is not None and self.noise_mm is not None:
            raise OptionError(
                f"noise_mm = {self.noise_mm:g} with a noise model ({self.noise_model.describe()}): two "
                "noises; give one (on the command line, --noise-mm or one of --noise-axes-mm, --noise-marks, "
                "--cmm-mpe)",
                "noise_mm",
            )
        if self.estimator == "maximum_likelihood" and self.monte_carlo:
            raise OptionError(
                f"monte_carlo = {self.monte_carlo} with estimator = 'maximum_likelihood' (the default): "
                "the Monte Carlo check re-runs the closed form; name estimator = 'closed_form' (on the "
                "command line, --estimator closed-form) to check the closed form, or give monte_carlo = 0 "
                "(the maximum likelihood's uncertainty is the inverse information at its estimate)",
                "monte_carlo",
            )

    @classmethod
    def given(cls, options: IdentifyOptions | None = None, **values: Any) -> IdentifyOptions:
        """``options``, or the options made of ``values`` (keywords of :func:`hardpoints.identify`):
        not both (a value left at its default does not count as given).

        Raises
        ------
        TypeError
            ``options`` that is not an IdentifyOptions, ``options`` given with other values, a
            keyword that is no option.
        """
        if options is None:
            return cls(**values)
        if not isinstance(options, cls):
            raise TypeError(f"options must be an IdentifyOptions, got {type(options).__name__} {options!r}")
        defaults = cls()
        changed = [
            name for name, value in values.items() if not _is(value, getattr(defaults, name, _MISSING))
        ]
        if changed:
            raise TypeError(
                f"give the options as options=IdentifyOptions(...) or as keywords, not both (options and "
                f"{', '.join(changed)} given)"
            )
        return options


_MISSING = object()


def _is(value: object, default: object) -> bool:
    """``value`` is the default (the same object, or an equal number or str)."""
    if value is default:
        return True
    try:
        return type(value) is type(default) and bool(value == default)
    except (TypeError, ValueError):  # an array, or something that cannot be compared
        return False


@dataclass(frozen=True)
class ReadOptions:
    """How a measurement is read for an identification (:func:`hardpoints.io.read_inputs`), checked
    when made.

    Attributes
    ----------
    label_map : path, optional
        IGES: a CSV ``label,part,mark`` naming the points.
    format : {"csv", "iges"}, optional
        The format of a measurement read from a stream (standard input); a file's comes from its suffix.
    frames : (int or None, int or None), optional
        C3D: the frames ``(first, last)`` to read, inclusive, either None (open); also its text
        ``"A:B"``, ``"A:"``, ``":B"``. None: every frame.
    every : int, optional
        C3D: keep every N-th frame read (at least 1; None: every frame).
    unknown_labels : {"error", "ignore"}, optional
        C3D: what to do with marker labels of no part (None: ``"error"``).

    Raises
    ------
    OptionError
        A value out of its range; the message starts with the option's name.
    TypeError
        A value of the wrong type.
    """

    label_map: str | os.PathLike[str] | None = _option(None, FilePath())
    format: str | None = _option(
        None,
        OneOf(
            STREAM_FORMATS,
            optional=True,
            hints=(("c3d", "C3D is read from its .c3d file, not from a stream"),),
        ),
    )
    frames: tuple[int | None, int | None] | None = _option(None, FrameRange())
    every: int | None = _option(None, Count(minimum=1, optional=True))
    unknown_labels: str | None = _option(None, OneOf(UNKNOWN_LABELS, optional=True))

    def __post_init__(self) -> None:
        _check_fields(self)

    @property
    def c3d(self) -> dict[str, Any]:
        """The options that apply to C3D input alone, by name: those given (not None)."""
        given = {"frames": self.frames, "every": self.every, "unknown_labels": self.unknown_labels}
        return {name: value for name, value in given.items() if value is not None}
