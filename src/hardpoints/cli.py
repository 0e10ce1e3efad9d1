"""The command line: argument parsing and printing only; the work is done by the library.

Every command that writes checks all its output paths before any work and writes its
outputs all or nothing (:func:`hardpoints.io.check_outputs`, :func:`hardpoints.io.write_outputs`).
Bad input and usage errors print one line on stderr (``hardpoints: error: ...``); warnings go
to stderr too (``hardpoints: warning: ...``), even with ``--quiet``, which hides only the
progress bars and the tables.

Exit status: 0 done, 1 bad input, 2 usage error, 3 a joint not determined by the data, 70
internal error (a bug), 130 interrupted (SIGINT or SIGTERM; no output is left half-written).
"""

from __future__ import annotations

import copy
import functools
import inspect
import math
import sys
import typing
from collections.abc import Callable
from dataclasses import dataclass
from gettext import gettext
from pathlib import Path
from typing import Annotated, Any, NoReturn, get_args

import click
from click.exceptions import Exit

from .errors import HardpointsError, InputError, OptionError
from .io import STDIN_NAME
from .noise import noise_from_flags
from .options import IdentifyOptions, ReadOptions, check_option, constraint

#: Exit status for bad input (any HardpointsError).
EXIT_BAD_INPUT = 1
#: Exit status for a usage error (an unknown option, a missing argument, a bad option value).
EXIT_USAGE = 2
#: Exit status when a joint is not determined by the data (unless --allow-undetermined).
EXIT_UNDETERMINED = 3
#: Exit status for a bug: an exception hardpoints did not raise on purpose.
EXIT_INTERNAL = 70
#: Exit status after SIGINT or SIGTERM; no output file is left half-written.
EXIT_INTERRUPTED = 130

EXIT_CODES_HELP = (
    "Exit status: 0 done; 1 bad input; 2 usage error; 3 a joint not determined by the data; 70 internal "
    "error (a bug); 130 interrupted."
)


# ---------------------------------------------------------------------------------- declarations
# Each command is a function whose parameters declare its command line, ``Annotated[type, Option(...)]``
# or ``Annotated[type, Argument(...)]``; @_command reads them into a click command when the command is
# first asked for (a run reads only the command it runs: about 1 ms of CPU per command). The types are
# converted only (str, int, float, bool: a flag, Path, list[str]: the rest of the arguments, each
# ``| None`` for an optional one); the values are checked by hardpoints.options and the commands.
class Option:
    """A command-line option as a command's parameter declares it: its names (``"--output", "-o"``),
    its help and, for an integer, its least value (shown as ``[x>=0]`` and checked as it is parsed).
    Its default is the parameter's; a parameter without one is a required option."""

    def __init__(self, *names: str, help: str, min: int | None = None) -> None:
        self.names, self.help, self.min = names, help, min


class Argument:
    """A positional argument as a command's parameter declares it: its help (under ``Arguments:``)."""

    def __init__(self, help: str) -> None:
        self.help = help


class _HelpedArgument(click.Argument):
    """A click argument with a help text, which click's arguments do not have."""

    def __init__(self, declarations: list[str], help: str, **attributes: Any) -> None:
        super().__init__(declarations, **attributes)
        self.argument_help = help


class _Command(click.Command):
    """A click command whose help lists its arguments, with their help, before its options."""

    def format_options(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [
            (
                f"{p.metavar or (p.name or '').upper()}{'...' if p.nargs != 1 else ''}",
                f"{p.argument_help}{'  [required]' if p.required else ''}",
            )
            for p in self.get_params(ctx)
            if isinstance(p, _HelpedArgument)
        ]
        if rows:
            with formatter.section("Arguments"):
                formatter.write_dl(rows)
        super().format_options(ctx, formatter)


class _Group(click.Group):
    """The ``hardpoints`` command: its commands listed in the order they are declared, each made into
    a click command (``builders``: name -> a function making it) the first time it is asked for; its
    help lists them by their help (``helps``) without making them."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.builders: dict[str, Callable[[], click.Command]] = {}
        self.helps: dict[str, str | None] = {}

    def list_commands(self, ctx: click.Context | None) -> list[str]:
        return list(self.builders)

    def get_command(self, ctx: click.Context | None, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.commands and cmd_name in self.builders:
            self.add_command(self.builders[cmd_name](), cmd_name)
        return self.commands.get(cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # click's listing, each command's first words as click shortens its help, from the help alone
        shown = [(name, click.Command(name, help=self.helps[name])) for name in self.builders]
        limit = formatter.width - 6 - max(len(name) for name, _ in shown)
        with formatter.section(gettext("Commands")):
            formatter.write_dl([(name, command.get_short_help_str(limit)) for name, command in shown])


class _PathType(click.ParamType):
    """A path, as given: no check on the file system (the commands check every input and output
    path themselves, each with a message naming its role)."""

    name = "path"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Path:
        return value if isinstance(value, Path) else Path(value)


_TYPES: dict[Any, click.ParamType] = {
    str: click.STRING,
    int: click.INT,
    float: click.FLOAT,
    Path: _PathType(),
}


def _parameter(name: str, annotation: Any, default: Any) -> click.Parameter:
    """The click parameter of a command's parameter ``name``: declared by ``annotation``
    (``Annotated[type, Option(...)]`` or ``Annotated[type, Argument(...)]``), default ``default``
    (``inspect.Parameter.empty``: required)."""
    kind, declared = get_args(annotation)[:2]
    kinds = (
        [k for k in get_args(kind) if k is not type(None)] if isinstance(kind, type(int | None)) else [kind]
    )
    (kind,) = kinds
    required = default is inspect.Parameter.empty
    # no default at all for a required one: click >= 8.3 takes an explicit None for a given value
    given = {"required": True} if required else {"default": default}
    if isinstance(declared, Argument):
        many = typing.get_origin(kind) is list
        kind = get_args(kind)[0] if many else kind
        return _HelpedArgument([name], declared.help, type=_TYPES[kind], nargs=-1 if many else 1, **given)
    if kind is bool:
        return click.Option([*declared.names, name], is_flag=True, help=declared.help, **given)
    kind_type = click.IntRange(min=declared.min) if declared.min is not None else _TYPES[kind]
    return click.Option(
        [*declared.names, name], type=kind_type, show_default=True, help=declared.help, **given
    )


def _command(name: str | None = None, *, epilog: str) -> Callable[[Callable], Callable]:
    """Make ``command`` the command ``name`` (default: its own name) of :data:`app`: its parameters
    as declared (see :class:`Option`), its docstring as its help, ``epilog`` after its options; the
    click command is made when first asked for (:class:`_Group`)."""

    def decorate(command: Callable) -> Callable:
        shown = name or command.__name__
        app.builders[shown] = functools.partial(_click_command, shown, command, epilog)
        app.helps[shown] = inspect.getdoc(command)
        return command

    return decorate


def _click_command(name: str, command: Callable, epilog: str) -> click.Command:
    """The click command ``name`` that ``command``'s parameters declare (see :func:`_command`)."""
    hints = typing.get_type_hints(command, include_extras=True)
    declared = inspect.signature(command).parameters.values()
    params = [_parameter(p.name, hints[p.name], p.default) for p in declared]
    lists = {p.name for p in params if p.nargs == -1}

    def run(**values: Any) -> Any:
        try:
            return command(**{k: list(v) if k in lists else v for k, v in values.items()})
        except KeyboardInterrupt:  # status 130, which main reports (click would print a blank line)
            raise Exit(EXIT_INTERRUPTED) from None

    return _Command(name, callback=run, params=params, help=inspect.getdoc(command), epilog=epilog)


def _version(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    if value:
        from . import __version__

        print(f"hardpoints {__version__}")
        ctx.exit()


@click.pass_context
def _main(ctx: click.Context) -> None:
    """hardpoints: locate ball joints, axes, sphere-on-line joints and bushings from marks measured in
    several load cases."""
    if ctx.invoked_subcommand is None:
        print(ctx.get_help())


app = _Group(
    "hardpoints",
    callback=_main,
    params=[
        click.Option(
            ["--version"],
            is_flag=True,
            is_eager=True,
            expose_value=False,
            callback=_version,
            help="Print the version and exit.",
        )
    ],
    context_settings={"help_option_names": ["-h", "--help"]},  # inherited by every command
    invoke_without_command=True,
    help="Recover the joints of an assembled mechanism (a car suspension) from CMM measurements. Units: mm. "
    + EXIT_CODES_HELP,
)


#: The measurement argument that stands for standard input (messages name it ``STDIN_NAME``).
STDIN = "-"


# ---------------------------------------------------------------------------------- shared options
# Every option of an options object (hardpoints.options) is declared here once, as @_command reads it:
# IDENTIFY_FLAGS (identify and batch) and READ_FLAGS (identify; fit takes --format). A command gets
# a whole table with @_takes; a command that shares one option alone uses its Annotated alias.
ReferenceOption = Annotated[
    str | None,
    Option(
        "--reference", help="Reference load case, a frame number for C3D (default: the first in the file)."
    ),
]
NoiseOption = Annotated[
    float | None,
    Option("--noise-mm", help="Mark noise, 1-sigma in mm (default: estimated from the residuals)."),
]
FormatOption = Annotated[
    str | None,
    Option(
        "--format",
        help="The format of a measurement read from standard input (-): csv, or iges (one file holding every "
        "load case). A file's format comes from its suffix.",
    ),
]


@dataclass(frozen=True)
class _Flag:
    """One command-line option of an options object: the field it sets and its declaration (an
    ``Annotated`` type; its default is the field's). An option that is not the field itself
    (``--no-uncertainty`` for ``uncertainty``) also gives its parameter, its default and
    ``to_field``, which turns its value into the field's. A field set by several options (``noise``:
    ``--noise-axes-mm``, ``--instrument-depth-axis``...) lists the others in ``more`` (parameter,
    declaration, default each); ``to_field`` then takes every one's value by its parameter's name."""

    field: str
    declaration: Any
    parameter: str | None = None
    default: Any = None
    to_field: Callable[..., Any] | None = None
    more: tuple[tuple[str, Any, Any], ...] = ()


def _flag(name: str, kind: Any, option: str, help: str, **flag: Any) -> _Flag:
    """The option ``name`` declared: the type it parses, its name on the command line, its
    help; ``flag``: what :class:`_Flag` takes besides."""
    return _Flag(name, Annotated[kind, Option(option, help=help)], **flag)


#: The options of IdentifyOptions on the command line (identify, batch): one entry per option.
IDENTIFY_FLAGS = (
    _Flag("reference", ReferenceOption),
    _flag("solver", str, "--solver", "Sphere-on-line solver: 'default' or 'paper' (Nelder-Mead)."),
    _Flag("noise_mm", NoiseOption),
    _flag(
        "noise_model",
        str | None,
        "--noise-axes-mm",
        "Mark noise per instrument axis, sigma_x,sigma_y,sigma_z in mm (z: the depth of an optical tracker); "
        "the instrument's frame by --instrument-depth-axis (default: the measurement frame's axes).",
        parameter="noise_axes_mm",
        default=None,
        to_field=lambda **values: noise_from_flags(**values),
        more=(
            (
                "instrument_depth_axis",
                Annotated[
                    str | None,
                    Option(
                        "--instrument-depth-axis",
                        help="The instrument's depth axis (its z) x,y,z in the measurement frame, for "
                        "--noise-axes-mm with sigma_x = sigma_y.",
                    ),
                ],
                None,
            ),
            (
                "noise_marks",
                Annotated[
                    Path | None,
                    Option(
                        "--noise-marks",
                        help="Mark noise per mark: a CSV part,mark,sigma_mm (1-sigma, mm; a row *,*,SIGMA "
                        "for the marks not listed).",
                    ),
                ],
                None,
            ),
            (
                "cmm_mpe",
                Annotated[
                    str | None,
                    Option(
                        "--cmm-mpe",
                        help="A CMM's maximum permissible error MPE = A + L/K (ISO 10360-2): A,K with A in "
                        "um, L the distance of a mark from the CMM's origin in mm; 1-sigma per coordinate "
                        "MPE / (2 sqrt 2) (docs/noise.md).",
                    ),
                ],
                None,
            ),
            (
                "cmm_origin_mm",
                Annotated[
                    str | None,
                    Option(
                        "--cmm-origin-mm",
                        help="The CMM's origin x,y,z (mm) in the measurement frame (default 0,0,0).",
                    ),
                ],
                None,
            ),
            (
                "estimate_noise_scale",
                Annotated[
                    bool,
                    Option(
                        "--estimate-noise-scale",
                        help="The noise model's numbers give its shape only: estimate one factor on it from "
                        "the residuals.",
                    ),
                ],
                False,
            ),
        ),
    ),
    _flag(
        "max_sigma_mm", float, "--max-sigma-mm", "Flag a joint whose 1-sigma exceeds this (mm; 'inf': never)."
    ),
    _flag("keep_outliers", bool, "--keep-outliers", "Report marks that do not fit their part but keep them."),
    _flag(
        "uncertainty",
        bool,
        "--no-uncertainty",
        "Skip the first-order uncertainty (throughput); joints judged on equations.",
        parameter="no_uncertainty",
        default=False,
        to_field=lambda off: "none" if off else "first_order",
    ),
    _flag(
        "estimator",
        str,
        "--estimator",
        "'maximum-likelihood' (the default: every ideal joint from every load case at once) or "
        "'closed-form' (the paper's, from the reference marks; the start of the other, and what "
        "--monte-carlo checks).",
        parameter="estimator",
        default="maximum-likelihood",
        to_field=lambda name: name.replace("-", "_"),
    ),
    _flag(
        "together",
        bool,
        "--pairwise",
        "Maximum likelihood: each ideal joint from its two parts alone, not a tree of ideal joints solved "
        "together.",
        parameter="pairwise",
        default=False,
        to_field=lambda off: not off,
    ),
    _flag(
        "monte_carlo",
        int,
        "--monte-carlo",
        "Check the uncertainty on N noisy re-runs (0: off); with --estimator closed-form.",
    ),
    _flag("seed", int | None, "--seed", "Seed of the Monte Carlo noise."),
)

#: The options of ReadOptions on the command line (identify; fit takes --format).
READ_FLAGS = (
    _flag("label_map", Path | None, "--label-map", "IGES: a CSV label,part,mark naming the points."),
    _Flag("format", FormatOption),
    _flag(
        "frames", str | None, "--frames", "C3D: the frames to read, A:B, A: or :B (inclusive; default: all)."
    ),
    _flag("every", int | None, "--every", "C3D: keep every N-th frame read (default: 1)."),
    _flag(
        "unknown_labels",
        str | None,
        "--unknown-labels",
        "C3D: 'error' (default) or 'ignore' for marker labels of "
        "no part ([marker_sets] of the mechanism file, else labels part.mark).",
    ),
)


def _declared(flag: _Flag, options: type) -> Any:
    """The flag's declaration; an integer option with the minimum of its declared constraint, for the
    command line to show (``[x>=0]``) and to check as it parses."""
    kind, info = get_args(flag.declaration)
    bound = getattr(constraint(options, flag.field), "minimum", None)
    if kind not in (int, int | None) or bound is None or info.min is not None:
        return flag.declaration
    info = copy.copy(info)
    info.min = bound
    return Annotated[kind, info]


def _takes(parameter: str, options: type, flags: tuple[_Flag, ...]) -> Callable[[Callable], Callable]:
    """Give a command the options ``flags`` on its command line, in place of its parameter
    ``parameter``, which receives them as one ``options`` object. The object is made (and so
    checked) before the command runs; a value it refuses is a usage error naming the option."""
    defaults = options()
    added = [
        inspect.Parameter(
            flag.parameter or flag.field,
            inspect.Parameter.KEYWORD_ONLY,
            default=flag.default if flag.parameter else getattr(defaults, flag.field),
            annotation=_declared(flag, options),
        )
        for flag in flags
    ] + [
        inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=declaration)
        for flag in flags
        for name, declaration, default in flag.more
    ]

    def decorate(command: Callable) -> Callable:
        @functools.wraps(command)
        def run(**values: Any) -> Any:
            given = {}
            try:
                for flag in flags:
                    value = values.pop(flag.parameter or flag.field)
                    if flag.more:
                        assert flag.to_field is not None and flag.parameter is not None  # (declared so)
                        more = {name: values.pop(name) for name, _, _ in flag.more}
                        given[flag.field] = flag.to_field(**{flag.parameter: value}, **more)
                    else:
                        given[flag.field] = flag.to_field(value) if flag.to_field else value
                built = options(**given)
            except OptionError as error:
                raise _usage(error) from None
            return command(**values, **{parameter: built})

        signature = inspect.signature(command)
        kept = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in signature.parameters.values()]
        at = [p.name for p in kept].index(parameter)
        run.__signature__ = signature.replace(parameters=kept[:at] + added + kept[at + 1 :])  # type: ignore[attr-defined]
        annotations = {k: v for k, v in command.__annotations__.items() if k != parameter}
        run.__annotations__ = annotations | {p.name: p.annotation for p in added}
        return run

    return decorate


def _flags(flags: tuple[_Flag, ...], *names: str) -> tuple[_Flag, ...]:
    return tuple(flag for flag in flags if flag.field in names)


def _usage(error: OptionError) -> click.BadParameter:
    """An option refused by the options object as a usage error (status 2), named as the command line
    names it (``noise_mm`` -> ``--noise-mm``)."""
    return click.BadParameter(error.usage, param_hint=f"'--{error.option.replace('_', '-')}'")


@_command(epilog=EXIT_CODES_HELP)
@_takes("options", IdentifyOptions, IDENTIFY_FLAGS)
@_takes("read", ReadOptions, READ_FLAGS)
def identify(
    *,
    measurements: Annotated[
        list[str],
        Argument(
            help="Measurement: one .csv file (load_case,part,mark,x,y,z in mm), one .c3d file (optical "
            "tracking: every frame a load case), or IGES: one .igs file holding every load case, one .igs "
            "file per load case, a directory or a pattern; '-': standard input, with --format.",
        ),
    ],
    mechanism: Annotated[Path, Option("--mechanism", "-m", help="Mechanism file (TOML) listing the joints.")],
    output: Annotated[
        str | None,
        Option(
            "--output",
            "-o",
            help="Write the result as JSON (schema hardpoints.result/2; above 5000 load cases the per-load-"
            "case arrays go to a .cases.npz beside it); '-': standard output.",
        ),
    ] = None,
    csv: Annotated[
        str | None, Option("--csv", help="Write the joint table as CSV; '-': standard output.")
    ] = None,
    iges: Annotated[
        str | None, Option("--iges", help="Write joint centres and axes (100 mm lines) as IGES.")
    ] = None,
    report: Annotated[
        str | None, Option("--report", help="Write a report: .html (interactive) or .png (static).")
    ] = None,
    read: ReadOptions,
    options: IdentifyOptions,
    allow_undetermined: Annotated[
        bool,
        Option("--allow-undetermined", help="Exit 0 even when a joint is not determined by the data."),
    ] = False,
    quiet: Annotated[
        bool, Option("--quiet", "-q", help="No progress bar, no table; warnings still go to stderr.")
    ] = False,
) -> None:
    """Identify every joint of the MEASUREMENTS and print the joint table (mm).

    Every output path is checked before the work; the outputs are written all or nothing. A joint
    not determined by the data exits with status 3 (its outputs are still written, flagged),
    unless --allow-undetermined.
    """
    from . import io
    from .pipeline import identify_handed

    from_stdin = _from_stdin(measurements, read.format)
    try:
        outputs = io.check_outputs(
            {
                "--output": output,
                "--output (sidecar)": _sidecar_of(output),
                "--csv": csv,
                "--iges": iges,
                "--report": report,
            },
            {
                "the measurement": [] if from_stdin else io.measurement_files(measurements),
                "the mechanism file": mechanism,
                "the label map": read.label_map,
            },
            stdout=("--output", "--csv"),
            stdin="the measurement" if from_stdin else None,
        )
        report_format = _report_format(report) if report is not None else None
        m, mech = io.read_inputs(
            _stdin() if from_stdin else measurements,
            mechanism,
            read,
            reference=options.reference,
            name=STDIN_NAME if from_stdin else None,
        )
        from .progress import progress_callback

        handed = [m]  # identify frees the file's points once it has its own copy, unless kept here
        if "--iges" not in outputs and "--report" not in outputs:
            del m
        with progress_callback("Identifying", enabled=not quiet) as tick:
            result = identify_handed(handed, mech, options=options, progress=tick)
        contents: list[tuple[io.OutputPath, Any]] = []
        if "--output" in outputs:
            write_json, write_npz = io.result_contents(result, outputs["--output"].path)
            contents.append((outputs["--output"], write_json))
            if write_npz is not None:  # the per-load-case arrays of a long sweep, beside the JSON
                contents.append((outputs["--output (sidecar)"], write_npz))  # or an older one removed
            if write_npz is None or write_npz is io.REMOVE:
                outputs.pop("--output (sidecar)", None)
        if "--csv" in outputs:
            from .io.table import joint_table_csv

            contents.append((outputs["--csv"], joint_table_csv(result)))
        if "--iges" in outputs:
            from .io.iges import result_iges_text

            text = result_iges_text(result, measurement=m, file_name=outputs["--iges"].path.name)
            contents.append((outputs["--iges"], text.encode("latin-1")))
        if "--report" in outputs:
            from .report import report_html, report_png

            page = report_html(result, m) if report_format == "html" else report_png(result, m)
            contents.append((outputs["--report"], page))
        io.write_outputs(contents)
    except OptionError as error:  # a C3D option for another format
        raise _usage(error) from None
    except HardpointsError as error:
        _fail(error)
    to_stdout = any(o.is_stdout for o in outputs.values())
    if not quiet and not to_stdout:
        _print_result(result)
        _print_written(outputs)
    _warn(result.warnings)
    if not result.all_determined and not allow_undetermined:
        undetermined = [j.name for j in result.joints if not j.well_determined]
        print(
            f"hardpoints: {len(undetermined)} joint(s) not determined by the data: {', '.join(undetermined)} "
            "(see the warnings; --allow-undetermined to exit 0)",
            file=sys.stderr,
        )
        raise Exit(EXIT_UNDETERMINED)


@_command("report", epilog=EXIT_CODES_HELP)
def report_command(
    result_path: Annotated[Path, Argument(help="A result.json (schema hardpoints.result/2, or /1).")],
    output: Annotated[
        str, Option("--output", "-o", help="The report to write; '-': standard output.")
    ] = "report.html",
    format: Annotated[
        str | None,
        Option(
            "--format",
            help="'html' (interactive, self-contained) or 'png'; default: from the suffix of --output.",
        ),
    ] = None,
    quiet: Annotated[bool, Option("--quiet", "-q", help="Do not say what was written.")] = False,
) -> None:
    """Write a report of RESULT_PATH: summary, 3D view, joint table, residuals, trajectories (mm)."""
    from . import io

    try:
        outputs = io.check_outputs(
            {"--output": output},
            {"the result file": result_path, "its sidecar": io.sidecar_path(result_path)},
            stdout=("--output",),
        )
        target = outputs["--output"]
        kind = _report_format(
            output, format if format is not None else ("html" if target.is_stdout else None)
        )
        result = io.read_result(result_path)
        from .report import report_html, report_png

        page = report_html(result) if kind == "html" else report_png(result)
        io.write_outputs([(target, page)])
    except HardpointsError as error:
        _fail(error)
    if not quiet:
        where = sys.stderr if target.is_stdout else sys.stdout
        size = len(page.encode("utf-8") if isinstance(page, str) else page)
        shown = "standard output" if target.is_stdout else str(output)
        print(f"wrote {shown}: the {kind.upper()} report of {result_path} ({_size(size)})", file=where)


@_command(epilog=EXIT_CODES_HELP)
def simulate(
    model: Annotated[
        str,
        Argument(help="A built-in model (mcpherson, mcpherson-rigid, double-wishbone) or a model file."),
    ],
    output: Annotated[
        str,
        Option(
            "--output",
            "-o",
            help="Measurement to write: marks.csv or marks.igs (.csv, .igs or .iges: the suffix chooses the "
            "format; none: .csv), and beside it marks.truth.json, marks.mechanism.toml.",
        ),
    ] = "marks.csv",
    fz: Annotated[
        str | None, Option("--fz", help="Vertical tyre forces, N, comma-separated: 1000,4000,7000.")
    ] = None,
    rack: Annotated[str | None, Option("--rack", help="Rack travels, mm, comma-separated: -40,0,40.")] = None,
    reference: Annotated[str | None, Option("--reference", help="Reference load case label.")] = None,
    noise_mm: Annotated[
        float, Option("--noise-mm", help="Gaussian noise on every coordinate, 1-sigma, mm.")
    ] = 0.0,
    seed: Annotated[
        int | None, Option("--seed", min=0, help="Seed of the noise and the body motion.")
    ] = None,
    body_motion: Annotated[
        bool, Option("--body-motion", help="Move the whole scene per load case (a re-placed CMM).")
    ] = False,
    skip_failed: Annotated[
        bool,
        Option(
            "--skip-failed",
            help="Leave out the load cases that find no equilibrium (named in a warning) instead of failing.",
        ),
    ] = False,
    quiet: Annotated[bool, Option("--quiet", "-q", help="Print nothing but warnings and errors.")] = False,
) -> None:
    """Simulate MODEL in every combination of --fz and --rack and write the marks, the truth and the
    mechanism file (mm, N); all three are written or none.

    A load case that finds no equilibrium (in up to 32 load steps) fails the command, named with its
    inputs, unless --skip-failed. Equilibria no real suspension reaches are warned of: a spring in
    tension, a loaded body (the wheel) steered beyond 45 degrees, a bushing turned beyond 30 degrees.
    """
    import warnings

    from . import io, sim

    try:
        check_option(IdentifyOptions, "noise_mm", noise_mm)
    except OptionError as error:
        raise _usage(error) from None
    forces, travels = _numbers(fz, "--fz"), _numbers(rack, "--rack")
    try:
        paths = io.simulation_paths(output)
        model_file = Path(model) if Path(model).is_file() else None
        outputs = io.check_outputs(
            {f"--output ({kind})": path for kind, path in paths.items()}, {"the model file": model_file}
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", sim.SimulationWarning)
            simulation = sim.simulate(
                io.read_model(model),
                fz=forces,
                rack=travels,
                reference=reference,
                noise_mm=noise_mm,
                seed=seed,
                body_motion=body_motion,
                skip_failed=skip_failed,
            )
        notes = [str(w.message) for w in caught if issubclass(w.category, sim.SimulationWarning)]
        for w in caught:  # any other warning goes on as if not caught
            if not issubclass(w.category, sim.SimulationWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        files = io.simulation_files(simulation, paths)
        io.write_outputs((outputs[f"--output ({kind})"], files[kind]) for kind in paths)
    except HardpointsError as error:
        failed = getattr(error, "failed_load_cases", ())
        if failed and not skip_failed and len(failed) < len(forces or [0]) * len(travels or [0]):
            _fail(f"{error} (--skip-failed leaves them out)")
        _fail(error)
    if not quiet:
        print(
            f"{simulation.model.name}: {len(simulation.load_cases)} load cases, reference "
            f"{simulation.reference!r}; largest residuals: "
            + ", ".join(f"{k} {v:.2g}" for k, v in simulation.residuals.items())
        )
        for kind, path in paths.items():
            print(f"  {kind}: {path}")
    _warn(notes)


@_command("fit", epilog=EXIT_CODES_HELP)
@_takes("read", ReadOptions, _flags(READ_FLAGS, "format"))
def fit_command(
    *,
    measurements: Annotated[
        list[str],
        Argument(
            help="Measurement: one .csv file (load_case,part,mark,x,y,z in mm), one .c3d file (labels "
            "part.mark) or IGES files, as for identify; '-': standard input, with --format.",
        ),
    ],
    model: Annotated[
        str,
        Option("--model", "-m", help="Model file (TOML, the simulator's format) with a [fit] table."),
    ],
    inputs: Annotated[
        Path, Option("--inputs", help="Loads CSV: load_case and one column per model input (N, mm).")
    ],
    output: Annotated[
        str | None,
        Option(
            "--output", "-o", help="Write the fit as JSON (schema hardpoints.fit/1); '-': standard output."
        ),
    ] = None,
    model_out: Annotated[
        str | None, Option("--model-out", help="Write the fitted model (TOML, the simulator's format).")
    ] = None,
    reference: ReferenceOption = None,
    read: ReadOptions,
    noise_mm: NoiseOption = None,
    max_iterations: Annotated[
        int, Option("--max-iterations", min=1, help="Levenberg-Marquardt iterations at most.")
    ] = 50,
    allow_undetermined: Annotated[
        bool,
        Option("--allow-undetermined", help="Exit 0 even when a parameter is not determined by the data."),
    ] = False,
    quiet: Annotated[
        bool, Option("--quiet", "-q", help="No progress bar, no table; warnings still go to stderr.")
    ] = False,
) -> None:
    """Fit the free parameters of MODEL ([fit] free) so that its equilibria under the loads of --inputs
    reproduce the MEASUREMENTS, and print each parameter start -> fitted +- 1-sigma (mm, N/mm, N*mm/rad).

    Every output path is checked before the work; the outputs are written all or nothing. A parameter
    not determined by the data, or a fit that does not converge, exits with status 3 (the outputs are
    still written, flagged), unless --allow-undetermined.
    """
    from . import io
    from .fit import fit as run_fit
    from .progress import progress_callback

    try:
        check_option(IdentifyOptions, "noise_mm", noise_mm)
    except OptionError as error:
        raise _usage(error) from None
    from_stdin = _from_stdin(measurements, read.format)
    try:
        model_file = Path(model) if Path(model).is_file() else None
        outputs = io.check_outputs(
            {"--output": output, "--model-out": model_out},
            {
                "the measurement": [] if from_stdin else io.measurement_files(measurements),
                "the model file": model_file,
                "the loads file": inputs,
            },
            stdout=("--output",),
            stdin="the measurement" if from_stdin else None,
        )
        start = io.read_model(model)
        m = io.read_measurement(
            _stdin() if from_stdin else measurements,
            reference=reference,
            format=read.format if from_stdin else None,
            name=STDIN_NAME if from_stdin else None,
        )
        loads = io.read_loads(inputs)
        with progress_callback("Fitting", enabled=not quiet) as tick:
            result = run_fit(m, start, loads, noise_mm=noise_mm, max_iterations=max_iterations, progress=tick)
        contents: list[tuple[io.OutputPath, Any]] = []
        if "--output" in outputs:
            contents.append((outputs["--output"], io.fit_json(result)))
        if "--model-out" in outputs:
            comment = f"{result.model.name}: fitted by hardpoints fit from {start.source} and {m.source}"
            contents.append((outputs["--model-out"], io.model_toml(result.model, comment=comment)))
        io.write_outputs(contents)
    except HardpointsError as error:
        _fail(error)
    to_stdout = any(o.is_stdout for o in outputs.values())
    if not quiet and not to_stdout:
        io.print_fit_table(result, sys.stdout)
        _print_written(outputs)
    _warn(result.warnings)
    if (not result.all_determined or not result.converged) and not allow_undetermined:
        undetermined = [p.name for p in result.parameters if not p.determined]
        reason = "the fit did not converge" if not result.converged else ""
        if undetermined:
            reason += ("; " if reason else "") + (
                f"{len(undetermined)} parameter(s) not determined by the data: {', '.join(undetermined)}"
            )
        print(f"hardpoints: {reason} (see the warnings; --allow-undetermined to exit 0)", file=sys.stderr)
        raise Exit(EXIT_UNDETERMINED)


@_command("export", epilog=EXIT_CODES_HELP)
def export_command(
    result_path: Annotated[
        Path | None, Argument(help="A result.json (schema hardpoints.result/2, or /1).")
    ] = None,
    format: Annotated[
        str | None,
        Option(
            "--format",
            help="adams (Adams/Car hardpoint table, TeimOrbit, mm), chrono (Chrono::Vehicle suspension JSON, "
            "SI units) or open-kinematics (corner geometry YAML, mm).",
        ),
    ] = None,
    output: Annotated[
        str | None, Option("--output", "-o", help="The file to write; '-': standard output.")
    ] = None,
    mechanism: Annotated[
        Path | None,
        Option("--mechanism", "-m", help="Mechanism file whose joints' export_name name the hardpoints."),
    ] = None,
    side: Annotated[
        str | None,
        Option(
            "--side", help="The side of the car the measured corner is on: left or right (default: from y)."
        ),
    ] = None,
    fit: Annotated[
        Path | None,
        Option(
            "--fit",
            help="A fit.json of the same mechanism: its bushing stiffnesses go to Chrono's Bushing Data.",
        ),
    ] = None,
    vehicle: Annotated[
        Path | None,
        Option(
            "--vehicle",
            help="A vehicle file (TOML, mm/kg/N/s): the masses, inertias, spring, damper, tyre the marks "
            "cannot give; without it, named placeholders of a generic passenger car.",
        ),
    ] = None,
    vehicle_template: Annotated[
        Path | None,
        Option("--vehicle-template", help="Write a vehicle file to fill in (every placeholder), and stop."),
    ] = None,
    quiet: Annotated[bool, Option("--quiet", "-q", help="Do not say what was written.")] = False,
) -> None:
    """Write the hardpoints of RESULT_PATH for Adams/Car, Chrono::Vehicle or open-kinematics, in the
    result's frame (X forward, Y left, Z up), left side (docs/export.md). Every value the format needs
    and the result cannot give is named in a warning."""
    from . import io
    from .io.export import FORMATS, read_vehicle
    from .io.export import vehicle_template as template_text

    if vehicle_template is not None:
        try:
            written = io.check_outputs({"--vehicle-template": str(vehicle_template)}, {}, stdout=())
            io.write_outputs([(written["--vehicle-template"], template_text())])
        except HardpointsError as error:
            _fail(error)
        if not quiet:
            print(f"wrote {vehicle_template}: a vehicle file to fill in (hardpoints export --vehicle)")
        return
    if result_path is None or format is None or output is None:
        raise click.BadParameter("give RESULT_PATH, --format and --output (or --vehicle-template FILE)")
    if format not in FORMATS:
        raise click.BadParameter(f"{format!r}: expected one of {', '.join(FORMATS)}", param_hint="'--format'")
    if side is not None and side not in ("left", "right"):
        raise click.BadParameter(f"{side!r}: expected left or right", param_hint="'--side'")
    try:
        outputs = io.check_outputs(
            {"--output": output},
            {
                "the result file": result_path,
                "its sidecar": io.sidecar_path(result_path),
                "the mechanism file": mechanism,
                "the fit file": fit,
                "the vehicle file": vehicle,
            },
            stdout=("--output",),
        )
        result = io.read_result(result_path)
        mech = io.read_mechanism(mechanism) if mechanism is not None else None
        fitted = io.read_fit(fit) if fit is not None else None
        data = read_vehicle(vehicle)
        text, warnings = io.export_text(result, format, mech, side=side, fit=fitted, vehicle=data)
        io.write_outputs([(outputs["--output"], text)])
    except HardpointsError as error:
        _fail(error)
    if not quiet:
        target = outputs["--output"]
        shown = "standard output" if target.is_stdout else str(output)
        print(
            f"wrote {shown}: the {format} export of {result_path}",
            file=sys.stderr if target.is_stdout else sys.stdout,
        )
    _warn(warnings)


BATCH_EXIT_CODES_HELP = (
    "Exit status: 0 every input done or up to date (joints not determined by the data included); 1 an input "
    "failed (every other file still written) or bad input; 2 usage error; 70 internal error (a bug); 130 "
    "interrupted (the results finished so far are kept)."
)


@_command("batch", epilog=BATCH_EXIT_CODES_HELP)
@_takes("options", IdentifyOptions, IDENTIFY_FLAGS)
def batch_command(
    *,
    inputs: Annotated[
        list[str],
        Argument(
            help="Measurements: paths or quoted glob patterns ('cars/*/marks.csv'; ** for any depth). Each "
            "match is one input: a .csv, .c3d or IGES file, or a directory of IGES files (mm).",
        ),
    ],
    output_dir: Annotated[
        Path,
        Option(
            "--output-dir",
            "-o",
            help="Folder of the results (created if missing): one JSON per input, named after it "
            "(cars/car01/marks.csv -> car01/marks.json), summary.csv (mm) and fleet.html.",
        ),
    ],
    mechanism: Annotated[
        Path | None, Option("--mechanism", "-m", help="Mechanism file (TOML) for every input.")
    ] = None,
    mechanism_name: Annotated[
        str | None,
        Option(
            "--mechanism-name",
            help="Instead of --mechanism: the mechanism file of this name beside each input.",
        ),
    ] = None,
    workers: Annotated[
        int | None, Option("--workers", min=1, help="Local worker processes (default: one per core).")
    ] = None,
    scheduler: Annotated[
        str | None,
        Option(
            "--scheduler",
            help="A running Dask scheduler (tcp://host:8786) instead of local processes; every worker must "
            "read the inputs at the same path.",
        ),
    ] = None,
    force: Annotated[
        bool,
        Option(
            "--force",
            help="Identify every input again, even one whose result is newer than it and its mechanism.",
        ),
    ] = False,
    options: IdentifyOptions,
    quiet: Annotated[
        bool,
        Option("--quiet", "-q", help="No progress bar, no summary paragraph; warnings still go to stderr."),
    ] = False,
) -> None:
    """Identify every input as identify does, on Dask (local processes, or a cluster with --scheduler), and
    write a result per input, summary.csv (one row per input and joint, mm) and fleet.html.

    Every output path is checked before the work. Each result is written all or nothing as soon as it is
    done; summary.csv and fleet.html together at the end. A failed input does not stop the others. An input
    whose result is newer than the input and its mechanism is skipped (up to date) unless --force.
    """
    from .batch import run_batch
    from .progress import progress_callback

    if (mechanism is None) == (mechanism_name is None):
        raise click.BadParameter(
            "give exactly one of --mechanism (one file for every input) and --mechanism-name (the file of "
            "that name beside each input)",
            param_hint="'--mechanism'",
        )
    if workers is not None and scheduler is not None:
        raise click.BadParameter(
            "--workers sets local processes, --scheduler uses a cluster's workers: give one",
            param_hint="'--workers'",
        )
    try:
        with progress_callback("Identifying inputs", enabled=not quiet) as tick:
            summary = run_batch(
                inputs,
                output_dir=output_dir,
                mechanism=mechanism,
                mechanism_name=mechanism_name,
                workers=workers,
                scheduler=scheduler,
                force=force,
                options=options,
                progress=tick,
            )
    except HardpointsError as error:
        _fail(error)
    except KeyboardInterrupt:  # a batch keeps each finished result: not the all-or-none of other commands
        print(
            f"hardpoints: interrupted: the results finished so far are kept in {output_dir}; summary.csv and "
            "fleet.html are not written (run the same command again to go on: finished inputs are skipped)",
            file=sys.stderr,
        )
        sys.exit(EXIT_INTERRUPTED)  # not Exit: main would add the all-or-none line of other commands
    if not quiet:
        print(summary.to_text())
    warned = [o for o in summary.outcomes if o.n_warnings]
    undetermined = [o for o in summary.outcomes if o.undetermined]
    notes = []
    if warned:
        notes.append(
            f"{sum(o.n_warnings for o in warned)} warnings in {len(warned)} of {len(summary.outcomes)} "
            f"inputs: see each result's warnings (their number: n_warnings in {summary.summary_path})"
        )
    if undetermined:
        notes.append(
            f"{len(undetermined)} of {len(summary.outcomes)} inputs have joints not determined by the data "
            f"(determined = false in {summary.summary_path}; their results are written)"
        )
    _warn(notes)
    if summary.failed:
        for outcome in summary.failed:
            message = outcome.error or "failed"
            shown = message if message.startswith(outcome.input) else f"{outcome.input}: {message}"
            print(f"hardpoints: error: {shown}", file=sys.stderr)
        print(
            f"hardpoints: error: {len(summary.failed)} of {len(summary.outcomes)} inputs failed; see "
            f"{summary.summary_path}",
            file=sys.stderr,
        )
        raise Exit(EXIT_BAD_INPUT)


@_command("plan", epilog=EXIT_CODES_HELP)
def plan_command(
    model: Annotated[
        str, Argument(help="A built-in model (mcpherson, double-wishbone, ...) or a model file.")
    ],
    inputs: Annotated[
        str | None,
        Option(
            "--inputs",
            help="Input ranges: 'fz=1000:7000, rack=-40:40' (start:stop[:count], 7 values by default); the "
            "candidates are every combination.",
        ),
    ] = None,
    candidates: Annotated[
        Path | None,
        Option("--candidates", help="The allowed load cases instead, as a loads CSV (load_case,fz,rack)."),
    ] = None,
    cases: Annotated[int, Option("--cases", help="Load cases to measure, the reference included.")] = 9,
    noise_mm: Annotated[float, Option("--noise-mm", help="Mark noise, 1-sigma in mm.")] = 0.02,
    criterion: Annotated[
        str,
        Option(
            "--criterion",
            help="worst: the worst joint's 95% error over its target (--for fit: the worst stiffness's "
            "relative 1-sigma); d-optimal: sum of log det.",
        ),
    ] = "worst",
    plan_for: Annotated[
        str,
        Option(
            "--for",
            help="joints: the ideal joints' locations; fit: the stiffnesses the model's [fit] table frees "
            "(hardpoints fit).",
        ),
    ] = "joints",
    target: Annotated[
        str | None,
        Option("--target", help="Target 95% error per ideal joint, mm: 'tie_rod_inner=2' (default 1 each)."),
    ] = None,
    compare: Annotated[
        Path | None,
        Option("--compare", help="A loads CSV to compare with (default: the paper's 9 load cases)."),
    ] = None,
    output: Annotated[
        str | None,
        Option("--output", "-o", help="Write the plan as a loads CSV; '-': standard output."),
    ] = None,
    quiet: Annotated[bool, Option("--quiet", "-q", help="No table; warnings still go to stderr.")] = False,
) -> None:
    """Choose the load cases to measure on MODEL within the --inputs ranges (or among --candidates), and
    print each joint's predicted 95% error for the plan beside the paper's protocol (or --compare);
    with --for fit, each free stiffness's predicted relative 1-sigma in hardpoints fit.

    The plan is written as a loads CSV that simulate, fit and a test crew can use. See docs/plan.md.
    """
    from . import io
    from .plan import parse_input_ranges, plan_load_cases, plan_table

    try:
        model_file = Path(model) if Path(model).is_file() else None
        outputs = io.check_outputs(
            {"--output": output},
            {
                "the model file": model_file,
                "the candidates file": candidates,
                "the compared loads file": compare,
            },
            stdout=("--output",),
        )
        corner = io.read_model(model)
        targets = _targets(target)
        plan = plan_load_cases(
            corner,
            None if inputs is None else parse_input_ranges(inputs, corner),
            candidates=None if candidates is None else io.read_loads(candidates),
            cases=cases,
            noise_mm=noise_mm,
            criterion=criterion,
            targets_mm=targets,
            compare=None if compare is None else io.read_loads(compare),
            plan_for=plan_for,
        )
        if "--output" in outputs:
            io.write_outputs([(outputs["--output"], io.loads_csv_text(plan.loads))])
    except HardpointsError as error:
        _fail(error)
    if not quiet and not any(o.is_stdout for o in outputs.values()):
        print(plan_table(plan, "compared" if compare is not None else "paper's 9"))
        _print_written(outputs)
    _warn(list(plan.notes))


def _targets(text: str | None) -> dict[str, float] | None:
    """``--target 'tie_rod_inner=2, front_ball=0.1'`` as joint -> mm; bad input names the item."""
    if text is None:
        return None
    out = {}
    for item in (part for part in text.split(",") if part.strip()):
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise InputError(f"--target {item.strip()!r}: write joint=mm, e.g. 'tie_rod_inner=2'") from None
    return out


@_command(epilog=EXIT_CODES_HELP)
def demo(
    folder: Annotated[
        str, Option("--folder", help="Where to write the simulated data and the results.")
    ] = "hardpoints-demo",
) -> None:
    """Reproduce the paper's validation: simulate the pseudo-McPherson in 9 positions, identify every
    joint, fit the model to the marks with the loads, and print both errors beside the paper's
    Table 1 (mm)."""
    import contextlib

    from . import io
    from .demo import run_demo
    from .progress import progress_callback

    try:
        paths = io.demo_paths(folder)
        created = io.prepare_folder(folder)
        try:
            outputs = io.check_outputs({f"the demo's {kind} file": path for kind, path in paths.items()})
            with progress_callback("Fitting the model") as tick:
                result = run_demo(progress=tick)
            files = io.demo_files(result, paths)
            io.write_outputs((outputs[f"the demo's {kind} file"], files[kind]) for kind in paths)
        except BaseException:
            if created:
                with contextlib.suppress(OSError):
                    Path(folder).rmdir()  # only if still empty: an earlier file is never removed
            raise
    except HardpointsError as error:
        _fail(error)
    print(
        "The paper's validation (Meissonnier et al. 2007, Table 1) beside this run: the built-in "
        f"'mcpherson' model in {len(result.load_cases)} positions ({', '.join(result.load_cases)}; reference "
        f"{result.reference}), no noise."
    )
    print()
    print(result.to_text())
    print()
    print(
        "identify: the joints from the marks alone; fit: the model fitted to the marks with the loads "
        "(hardpoints fit), started with its free hardpoints 3-8 mm and its stiffnesses 0.6-1.5x off; "
        "in brackets, the 95% bound each states (mm, deg)."
    )
    print(
        f"simulated in {result.simulate_seconds:.2f} s, identified in {result.identify_seconds:.3f} s, "
        f"fitted in {result.fit_seconds:.1f} s; files in {folder}/"
    )
    for kind, path in paths.items():
        print(f"  {kind}: {path}")


# ---------------------------------------------------------------------------------- helpers
#: An example value of each comma-separated option, for its messages.
_LIST_EXAMPLES = {"--fz": "1000,4000,7000", "--rack": "-40,0,40"}


def _numbers(text: str | None, option: str) -> list[float] | None:
    """A comma-separated option (``--fz 1000,4000``) as numbers; a one-line usage error naming the
    option and the item at fault (an empty one, as in ``1000,,4000``, included)."""
    if text is None:
        return None
    items = text.split(",")
    expected = f"expected finite numbers separated by commas, e.g. {option} {_LIST_EXAMPLES[option]}"
    values = []
    for k, item in enumerate(items, 1):
        if not item.strip():
            where = "the whole value" if len(items) == 1 else f"item {k} of {len(items)}"
            raise click.BadParameter(f"{text!r}: {where} is empty; {expected}", param_hint=f"'{option}'")
        try:
            value = float(item)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise click.BadParameter(
                f"{text!r}: {expected}; item {k}, {item.strip()!r}, is not one", param_hint=f"'{option}'"
            )
        values.append(value)
    return values


def _from_stdin(measurements: list[str], format: str | None) -> bool:
    """True when the measurement is ``-``, standard input; usage errors for ``-`` without ``--format``
    (a stream has no suffix), ``-`` beside files, and ``--format`` without ``-`` (its value is
    :class:`~hardpoints.options.ReadOptions`' to check)."""
    from .io import STREAM_FORMATS

    if STDIN not in measurements:
        if format is not None:
            raise click.BadParameter(
                f"{format!r}: --format is the format of a measurement read from standard input (-); a file's "
                "format comes from its suffix (.csv, .c3d, .igs)",
                param_hint="'--format'",
            )
        return False
    if len(measurements) > 1:
        raise click.BadParameter(
            "- (standard input) holds a whole measurement and is given alone, without files",
            param_hint="'MEASUREMENTS...'",
        )
    choices = " or ".join(f"--format {kind}" for kind in STREAM_FORMATS)
    if format is None:
        raise click.BadParameter(
            "the measurement is read from standard input, which has no suffix to tell its format: give "
            + choices,
            param_hint="'-'",
        )
    return True


def _stdin() -> Any:
    """Standard input as bytes (its buffer), or as text if it has none; bad input if it is closed."""
    if sys.stdin is None:
        raise InputError(f"{STDIN_NAME}: standard input is closed; give the measurement file instead of -")
    return getattr(sys.stdin, "buffer", sys.stdin)


def _sidecar_of(output: str | None) -> Path | None:
    """The sidecar beside a result file (checked with the outputs), or None for none or a bad path."""
    if output is None or output == "-" or not Path(output).name:
        return None  # no file, standard output, or a path check_outputs refuses anyway
    from .io import sidecar_path

    return sidecar_path(output)


def _report_format(path: str | Path, format: str | None = None) -> str:
    """The report format: ``format`` if given, else from the suffix; checked before any work."""
    from .report import check_format, format_for_path

    kind = format_for_path(path) if format is None else format
    check_format(kind)
    return kind


def _fail(error: object) -> NoReturn:
    message = " ".join(str(error).split())
    print(f"hardpoints: error: {message}", file=sys.stderr)
    raise Exit(EXIT_BAD_INPUT)


def _warn(warnings: list[str]) -> None:
    sys.stdout.flush()  # what was printed comes first, in a terminal or a joined log
    for warning in warnings:
        print(f"hardpoints: warning: {' '.join(warning.split())}", file=sys.stderr)


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e5 else f"{n / 1e3:.0f} kB"


def _print_written(outputs: dict) -> None:
    if outputs:
        print("wrote " + ", ".join(f"{o.path} ({label})" for label, o in outputs.items()))


def _print_result(result) -> None:
    """The joint table, its legend and each joint's notes, on stdout; no cell is ever cut short."""
    from .io.table import print_joint_table

    print_joint_table(result, sys.stdout)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``hardpoints`` command: run it on ``argv`` (default ``sys.argv[1:]``), then exit.

    Exit status: see :data:`EXIT_CODES_HELP`. A usage error prints one line, as bad input does. A
    bug (any exception that is not a HardpointsError) prints one line asking for a report;
    ``HARDPOINTS_DEBUG=1`` shows the traceback instead. SIGTERM ends the command as SIGINT does
    (status 130 and the outputs of the run written all or nothing).
    """
    import atexit
    import gc
    import os
    import signal
    import threading
    import warnings

    def terminate(signum, frame):
        raise KeyboardInterrupt

    # At the interpreter's exit, the objects alive then are left to the operating system rather than
    # traced by its last garbage collections: about 25 ms of the 0.35 s of CPU of ``hardpoints
    # identify`` on the example, 40 ms of ``hardpoints --help`` (fresh processes taking turns with the
    # tree before: ``python benchmarks/bench_cli.py --against``). Only cycles go uncollected then: the
    # outputs are written and closed before ``main`` returns (a batch's cluster closed), an object
    # freed by its last reference still is, the streams are flushed and the other exit handlers run.
    atexit.unregister(gc.freeze)  # registered once, however often main runs in one process
    atexit.register(gc.freeze)

    if not os.environ.get("HARDPOINTS_DEBUG"):
        # NumPy's floating-point RuntimeWarnings are for developers; what they mean for the user's data
        # is said in the result, its warnings and its errors, one line each.
        warnings.filterwarnings("ignore", category=RuntimeWarning)

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, terminate)
    try:
        code = app(args=argv, prog_name="hardpoints", standalone_mode=False)
    except click.ClickException as error:  # a usage error: one line, status 2
        ctx = getattr(error, "ctx", None)
        command = ctx.command_path if ctx is not None else "hardpoints"
        message = " ".join(error.format_message().split())
        print(f"hardpoints: error: {message} (see {command} --help)", file=sys.stderr)
        sys.exit(EXIT_USAGE)
    except (click.Abort, KeyboardInterrupt):
        code = EXIT_INTERRUPTED
    except Exception as error:  # noqa: BLE001 - the last line of defence of a command-line tool
        if os.environ.get("HARDPOINTS_DEBUG"):
            raise
        print(
            f"hardpoints: internal error: {type(error).__name__}: {error} (a bug: please report it, with "
            "HARDPOINTS_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        sys.exit(EXIT_INTERNAL)
    if code == EXIT_INTERRUPTED:  # a KeyboardInterrupt in a command (_command)
        print("hardpoints: interrupted (the outputs of a run are written all or none)", file=sys.stderr)
    sys.exit(code if isinstance(code, int) else 0)
