"""Many inputs, one identification each, on Dask: ``hardpoints batch`` (``docs/batch.md``).

:func:`run_batch` identifies every input (a measurement: a ``.csv``, ``.c3d`` or IGES file, or a
directory of IGES files) with its mechanism, as ``hardpoints identify`` would, on Dask workers,
and writes into the output folder:

- one result per input (JSON, schema ``hardpoints.result/2``), named after the input: its path
  relative to the inputs' common folder, its suffix replaced by ``.json`` (a directory:
  ``.json`` appended), so ``cars/car01/marks.csv`` and ``cars/car02/marks.csv`` give
  ``results/car01/marks.json`` and ``results/car02/marks.json`` (:func:`result_paths`);
- ``summary.csv``: one row per input and joint (:mod:`hardpoints.io.summary`);
- ``fleet.html``: each joint's location across the inputs (:func:`hardpoints.report.fleet_html`).

**The outputs.** Every output path is checked before any work (an output that is an input, or
not a regular file, is refused; the output folder and its subfolders are created). Each
input's result is written completely or not at all as soon as it arrives, so that an interrupted
run keeps what it finished; ``summary.csv`` and ``fleet.html`` are written together at the end,
all or nothing. The process that calls :func:`run_batch` writes every file: the workers read
the inputs and return bytes.

**Reruns.** An input whose result is newer than the input (a directory: than every file in it)
and than its mechanism file is ``up to date``: it is not identified again, and its rows are read
back from its result. ``force=True`` identifies every input again. The rule looks at the
files' modification times only: after changing an identification option, use ``force``.

**Dask.** Local processes by default (a ``LocalCluster`` of ``workers`` single-threaded
processes, as many as the cores by default), a running scheduler with ``scheduler=
"tcp://host:8786"``, or a ``client`` of the caller's. The workers read the inputs by their
absolute path: on a cluster, the inputs (and the mechanism files) must be readable at the same
path on every worker, and hardpoints installed in the same version. ``dask`` and
``distributed`` are imported only here, when a batch runs (the ``batch`` extra:
``pip install "hardpoints[batch]"``).

A failed input (a file that cannot be read, a mechanism that does not fit it, any
:class:`~hardpoints.errors.HardpointsError`, or an unexpected exception in a worker, which is a
bug) is reported in the summary with its error and does not stop the others. A joint the data do
not determine is not a failure: its result is written, with ``determined`` false.
"""

from __future__ import annotations

import contextlib
import glob
import io as _io
import itertools
import os
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import HardpointsError, InputError, OutputError
from .io.summary import failed_row, summary_rows
from .options import IdentifyOptions

__all__ = [
    "BatchError",
    "BatchSummary",
    "InputOutcome",
    "INSTALL_HINT",
    "SUMMARY_NAME",
    "FLEET_NAME",
    "expand_inputs",
    "result_paths",
    "run_batch",
]

#: The summary's file name in the output folder.
SUMMARY_NAME = "summary.csv"
#: The fleet page's file name in the output folder.
FLEET_NAME = "fleet.html"
#: What to do when dask is missing.
INSTALL_HINT = 'hardpoints batch needs dask: pip install "hardpoints[batch]"'
#: Seconds to wait for a scheduler to answer, and for a scheduler without workers to get one.
CONNECT_TIMEOUT_S = 20.0
_MAGIC = "*?["


class BatchError(HardpointsError):
    """A batch cannot run: dask missing, no scheduler at the address, conflicting arguments."""


@dataclass
class InputOutcome:
    """What became of one input.

    Attributes
    ----------
    input : str
        The input as the run found it (the path its pattern matched).
    status : {"done", "up to date", "failed"}
    result : str or None
        The result file written (or found up to date); None for a failed input.
    error : str or None
        Why the input failed (one line); None otherwise.
    rows : list of dict
        Its rows of the summary (:func:`hardpoints.io.summary.summary_rows`; mm).
    n_warnings : int
        Warnings in its result (0 for a failed input).
    undetermined : tuple of str
        The joints the data do not determine.
    seconds : float or None
        Time a worker took on it (reading, identifying, making the JSON); None when not identified.
    """

    input: str
    status: str
    result: str | None = None
    error: str | None = None
    rows: list[dict[str, Any]] = field(default_factory=list)
    n_warnings: int = 0
    undetermined: tuple[str, ...] = ()
    seconds: float | None = None


@dataclass
class BatchSummary:
    """The outcome of :func:`run_batch`.

    Attributes
    ----------
    outcomes : list of InputOutcome
        One per input, in the run's order (sorted paths).
    output_dir : Path
    summary_path, fleet_path : Path
        ``summary.csv`` and ``fleet.html`` in ``output_dir``.
    seconds : float
        Wall time of the whole run (checks, Dask, writing).
    n_workers : int or None
        Dask workers the run had; None when every input was up to date (no Dask started).
    """

    outcomes: list[InputOutcome]
    output_dir: Path
    summary_path: Path
    fleet_path: Path
    seconds: float
    n_workers: int | None

    def _with(self, status: str) -> list[InputOutcome]:
        return [o for o in self.outcomes if o.status == status]

    @property
    def done(self) -> list[InputOutcome]:
        """The inputs identified in this run."""
        return self._with("done")

    @property
    def up_to_date(self) -> list[InputOutcome]:
        """The inputs skipped: their result was newer than the input and its mechanism."""
        return self._with("up to date")

    @property
    def failed(self) -> list[InputOutcome]:
        """The inputs that failed (their error in ``error``)."""
        return self._with("failed")

    @property
    def rows(self) -> list[dict[str, Any]]:
        """Every row of the summary, in order (``summary.csv``)."""
        return [row for outcome in self.outcomes for row in outcome.rows]

    @property
    def throughput(self) -> float:
        """Inputs identified per second of the whole run (0 when none was)."""
        return len(self.done) / self.seconds if self.done and self.seconds > 0 else 0.0

    def to_text(self) -> str:
        """One paragraph: inputs done, up to date and failed, time, throughput, where the files are."""
        n = len(self.outcomes)
        where = "no Dask workers needed" if self.n_workers is None else _count(self.n_workers, "Dask worker")
        text = (
            f"{_count(n, 'input')} in {self.seconds:.1f} s ({where}): {len(self.done)} done, "
            f"{len(self.up_to_date)} up to date, {len(self.failed)} failed"
        )
        if self.done:
            text += f"; {self.throughput:.3g} inputs identified per second"
        undetermined = [o for o in self.outcomes if o.undetermined]
        if undetermined:
            text += (
                f"; {_count(len(undetermined), 'input')} with joints not determined by the data (written, "
                "determined = false in the summary)"
            )
        return (
            f"{text}. Wrote {self.summary_path} and {self.fleet_path}; one result (JSON) per input in "
            f"{self.output_dir}."
        )


def _count(n: int, what: str) -> str:
    return f"{n} {what}" if n == 1 else f"{n} {what}s"


# ---------------------------------------------------------------------------------- the inputs
def expand_inputs(inputs: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> list[str]:
    """The inputs that patterns and paths name: sorted, each once.

    Parameters
    ----------
    inputs : path or pattern, or a sequence of them
        A path (file or directory) or a glob pattern (``*``, ``?``, ``[...]``; ``**`` matches
        any depth of folders). Each match is one input.

    Returns
    -------
    list of str
        The paths as the patterns spell them, sorted, duplicates (the same file named twice) left out.

    Raises
    ------
    InputError
        No input given, a pattern that matches nothing, a path that does not exist.
    """
    items = [inputs] if isinstance(inputs, str | os.PathLike) else list(inputs)
    if not items:
        raise InputError(
            "no input given: name measurement files, directories or patterns ('cars/*/marks.csv')"
        )
    found: dict[str, str] = {}
    for item in items:
        text = os.fspath(item)
        if any(c in text for c in _MAGIC):
            matches = glob.glob(text, recursive=True)
            if not matches:
                raise InputError(
                    f"no input matches the pattern {text!r} (in the folder {os.getcwd()}); check the pattern"
                )
        elif os.path.exists(text):
            matches = [text]
        else:
            raise InputError(f"{text}: no such file or directory")
        for match in matches:
            found.setdefault(os.path.normcase(os.path.abspath(match)), os.path.normpath(match))
    return sorted(found.values())


def result_paths(inputs: Sequence[str], output_dir: str | os.PathLike[str]) -> list[Path]:
    """The result file of each input: its path relative to the inputs' common folder, in ``output_dir``.

    The common folder is the deepest folder holding every input (for one input, its own folder).
    The input's suffix is replaced by ``.json``; a directory (of IGES files) gets ``.json``
    appended: ``cars/car01/marks.csv`` -> ``<output_dir>/car01/marks.json``,
    ``cars/car01/cases/`` -> ``<output_dir>/car01/cases.json``.

    Raises
    ------
    InputError
        Two inputs that would write the same result (``marks.csv`` and ``marks.igs`` in one
        folder): both are named; rename one, or run them in two batches.
    """
    absolute = [Path(os.path.abspath(p)) for p in inputs]
    if not absolute:
        return []
    base = Path(os.path.commonpath([str(p.parent) for p in absolute]))
    out = Path(output_dir)
    paths: list[Path] = []
    seen: dict[str, str] = {}
    for shown, path in zip(inputs, absolute):
        relative = path.relative_to(base)
        name = (relative.name if path.is_dir() else relative.stem) + ".json"
        target = out / relative.parent / name
        key = os.path.normcase(str(target))
        if key in seen:
            raise InputError(
                f"{seen[key]} and {shown} would both write the result {target}: rename one of them, or run "
                "them in two batches with different --output-dir"
            )
        seen[key] = shown
        paths.append(target)
    return paths


# ---------------------------------------------------------------------------------- the run
def run_batch(
    inputs: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    output_dir: str | os.PathLike[str],
    mechanism: str | os.PathLike[str] | None = None,
    mechanism_name: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    force: bool = False,
    options: IdentifyOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
    **identify_options: Any,
) -> BatchSummary:
    """Identify every input on Dask and write a result per input, ``summary.csv`` and ``fleet.html``.

    Parameters
    ----------
    inputs : path or pattern, or a sequence of them
        Measurements (see :func:`expand_inputs`): each match is one input, a ``.csv``, ``.c3d``
        or IGES file (every load case in it) or a directory of IGES files (one per load case).
    output_dir : path
        Where the files go (created if missing; see :func:`result_paths` for the names).
    mechanism : path, optional
        One mechanism file (TOML) for every input. Exactly one of ``mechanism`` and
        ``mechanism_name``.
    mechanism_name : str, optional
        The name of a mechanism file found beside each input (in the same folder; for a
        directory input, beside the directory). An input without one fails, the others go on.
    workers : int, optional
        Local worker processes (one thread each); default: as many as the cores (at most one per
        input to identify). Not with ``scheduler`` or ``client``.
    scheduler : str, optional
        The address of a running Dask scheduler (``tcp://host:8786``).
    client : distributed.Client, optional
        A client of the caller's; it is left open.
    force : bool
        Identify every input again, even those whose result is up to date.
    options : IdentifyOptions, optional
        How every input is identified (:class:`hardpoints.IdentifyOptions`; ``reference`` as for
        ``hardpoints identify --reference``, a frame number for C3D).
    progress : callable, optional
        ``progress(done, total)`` as the inputs to identify complete.
    **identify_options
        Instead of ``options``: its fields as keywords, as for :func:`hardpoints.identify`
        (``solver="paper"``, ``noise_mm=0.02``, ``estimator="closed_form"``...; the defaults are
        identify's: the maximum likelihood).

    Returns
    -------
    BatchSummary
        Every input's outcome; nothing is raised for a failed input.

    Raises
    ------
    BatchError
        Conflicting arguments, dask not installed, no scheduler at ``scheduler``.
    OptionError, TypeError
        An identify option out of its range or of the wrong type (as :class:`IdentifyOptions` says).
    InputError, MechanismError
        No input matches a pattern, two inputs would write the same result, the shared
        ``mechanism`` cannot be read.
    OutputError
        An output path refused before any work (an input, a folder, a device...), or
        ``summary.csv`` and ``fleet.html`` could not be written.
    """
    start = time.perf_counter()
    options = IdentifyOptions.given(options, **identify_options)
    _check_arguments(mechanism, mechanism_name, workers, scheduler, client)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable progress(done, total), got {progress!r}")
    distributed = _import_distributed()
    shown = expand_inputs(inputs)
    results = result_paths(shown, output_dir)
    output_dir = Path(output_dir)
    if mechanism is not None:
        mechanism_files = [Path(mechanism) for _ in shown]
    else:
        assert mechanism_name is not None  # _check_arguments: exactly one of the two
        mechanism_files = [Path(os.path.abspath(p)).parent / mechanism_name for p in shown]
    created = _make_folders([output_dir, *{r.parent for r in results}])
    try:
        outputs = _check_outputs(shown, results, mechanism_files, output_dir)
        from . import io
        from .report import check_format

        check_format("html")
        shared = io.read_mechanism(mechanism) if mechanism is not None else None
        outcomes: list[InputOutcome | None] = [None] * len(shown)
        tasks = []
        for k, (path, result, mech_file) in enumerate(zip(shown, results, mechanism_files)):
            if shared is None and not mech_file.is_file():
                outcomes[k] = _failed(
                    path,
                    f"{path}: no mechanism file {mechanism_name!r} beside it ({mech_file} not found); put "
                    "one there, or give one for every input with --mechanism",
                )
                continue
            if not force:
                outcomes[k] = _up_to_date(path, result, mech_file)
                if outcomes[k] is not None:
                    continue
            tasks.append(
                _Task(
                    index=k,
                    shown=path,
                    absolute=os.path.abspath(path),
                    result_name=result.name,
                    result_path=str(result),
                    mechanism=shared if shared is not None else str(mech_file.absolute()),
                    options=options,
                )
            )
        n_workers = None
        if tasks:
            with _dask_client(distributed, workers, scheduler, client, len(tasks)) as (
                dask_client,
                n_workers,
            ):
                for task, outcome in _identified(distributed, dask_client, tasks, progress, n_workers):
                    outcomes[task.index] = _written(task, outcome, outputs)
        done = [o for o in outcomes if o is not None]
        _write_summary(done, outputs, inputs)
    finally:
        _remove_empty(
            created
        )  # those still empty: the folders of inputs that failed, or of a run stopped early
    return BatchSummary(
        outcomes=done,
        output_dir=output_dir,
        summary_path=outputs["the summary"].path,
        fleet_path=outputs["the fleet page"].path,
        seconds=time.perf_counter() - start,
        n_workers=n_workers,
    )


def _check_arguments(mechanism, mechanism_name, workers, scheduler, client) -> None:
    """The batch's own arguments (where the mechanism is, where the workers are), before any work."""
    if (mechanism is None) == (mechanism_name is None):
        raise BatchError(
            "give exactly one of mechanism (one file for every input) and mechanism_name (the file of that "
            "name beside each input)"
        )
    if mechanism_name is not None and (
        not isinstance(mechanism_name, str)
        or not mechanism_name.strip()
        or Path(mechanism_name).name != mechanism_name
    ):
        raise BatchError(
            f"mechanism_name {mechanism_name!r}: expected a file name (no folder), e.g. 'mechanism.toml'"
        )
    if sum(x is not None for x in (workers, scheduler, client)) > 1:
        raise BatchError("give at most one of workers (local processes), scheduler and client")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int):
            raise TypeError(f"workers must be an int, got {type(workers).__name__} {workers!r}")
        if workers < 1:
            raise BatchError(f"workers = {workers}: expected at least 1")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise BatchError(f"scheduler {scheduler!r}: expected an address such as tcp://127.0.0.1:8786")


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise BatchError(INSTALL_HINT) from None
    return distributed


# ---------------------------------------------------------------------------------- the outputs
def _make_folders(folders: Sequence[Path]) -> list[Path]:
    """Create the missing folders (parents first); returns those created, to remove if the run stops."""
    created: list[Path] = []
    for folder in sorted(set(folders), key=lambda p: len(p.parts)):
        missing = []
        probe = folder
        while not probe.exists() and probe != probe.parent:
            missing.append(probe)
            probe = probe.parent
        if probe.exists() and not probe.is_dir():
            _remove_empty(created)
            what = "a file" if probe.is_file() else "a device or another special file"
            raise OutputError(
                f"cannot write into {folder}: {probe} is {what}, not a folder; give another --output-dir"
            )
        for path in reversed(missing):
            try:
                path.mkdir()
            except FileExistsError:
                if not path.is_dir():
                    _remove_empty(created)
                    raise OutputError(f"cannot write into {folder}: {path} is not a folder") from None
                continue
            except OSError as error:
                _remove_empty(created)
                raise OutputError(f"cannot create the folder {path}: {error.strerror or error}") from None
            created.append(path)
    return created


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders this run created, deepest first, if still empty (a written file stays)."""
    for folder in reversed(folders):
        with contextlib.suppress(OSError):
            folder.rmdir()


def _check_outputs(
    shown: list[str], results: list[Path], mechanism_files: list[Path], output_dir: Path
) -> dict[str, Any]:
    """Every output checked as :func:`hardpoints.io.check_outputs` checks them, in linear time.

    ``check_outputs`` compares every output with every input; a fleet of a thousand inputs has
    two thousand outputs, so the comparison goes through dicts of resolved paths and inodes, and
    ``check_outputs`` is called on each output alone (and, on a collision, on the pair, for its
    message).
    """
    from .io import check_outputs, measurement_files, sidecar_path

    named_inputs: list[tuple[str, Path]] = []
    for path in shown:
        try:
            files = measurement_files(path)
        except HardpointsError:  # the worker reports it; the path itself is still an input
            files = []
        named_inputs += [("the input", Path(path)), *(("a file of the input", Path(f)) for f in files)]
    named_inputs += [("the mechanism file", m) for m in dict.fromkeys(mechanism_files) if m.exists()]
    by_path: dict[str, tuple[str, Path]] = {}
    by_inode: dict[tuple[int, int], tuple[str, Path]] = {}
    for what, input_path in named_inputs:
        by_path.setdefault(os.path.realpath(input_path), (what, input_path))
        with contextlib.suppress(OSError):
            info = os.stat(input_path)
            by_inode.setdefault((info.st_dev, info.st_ino), (what, input_path))
    wanted: dict[str, Path] = {}
    for path, result in zip(shown, results):
        wanted[f"the result of {path}"] = result
        wanted[f"the sidecar of the result of {path}"] = sidecar_path(result)
    wanted["the summary"] = output_dir / SUMMARY_NAME
    wanted["the fleet page"] = output_dir / FLEET_NAME
    checked: dict[str, Any] = {}
    targets: dict[str, str] = {}
    target_inodes: dict[tuple[int, int], str] = {}
    for label, output_path in wanted.items():
        output = check_outputs({label: output_path})[label]
        assert output.target is not None  # standard output is not allowed here: a file
        inode = None
        with contextlib.suppress(OSError):
            info = os.stat(output.target)
            inode = (info.st_dev, info.st_ino)
        hit = by_path.get(str(output.target)) or (by_inode.get(inode) if inode else None)
        if hit is not None:
            check_outputs({label: output_path}, {hit[0]: hit[1]})  # raises, naming both
            raise OutputError(f"{label} {output_path} is {hit[0]} {hit[1]}; choose another --output-dir")
        other = targets.get(str(output.target)) or (target_inodes.get(inode) if inode else None)
        if other is not None:
            check_outputs({other: wanted[other], label: output_path})  # raises, naming both
            raise OutputError(f"{other} and {label} are the same file {output_path}")
        targets[str(output.target)] = label
        if inode:
            target_inodes[inode] = label
        checked[label] = output
    return checked


def _up_to_date(path: str, result: Path, mechanism_file: Path) -> InputOutcome | None:
    """The outcome of an input whose result is newer than the input and its mechanism, else None."""
    from .io import measurement_files, read_result

    try:
        written = os.stat(result).st_mtime_ns
        sources: list[str | Path] = [path, *_files_of(path, measurement_files), mechanism_file]
        newest = max(os.stat(f).st_mtime_ns for f in sources)
    except (OSError, ValueError):
        return None
    if written <= newest:
        return None
    try:
        earlier = read_result(result)
    except HardpointsError:  # an unreadable earlier result is made again
        return None
    return _outcome(earlier, path, "up to date", str(result))


def _files_of(path: str, measurement_files) -> list[Path]:
    if not os.path.isdir(path):
        return []
    try:
        return measurement_files(path)
    except HardpointsError:
        return [Path(path, name) for name in os.listdir(path)]


def _outcome(
    result: Any, path: str, status: str, result_path: str, seconds: float | None = None
) -> InputOutcome:
    return InputOutcome(
        input=path,
        status=status,
        result=result_path,
        rows=summary_rows(result, input=path, status=status, result_path=result_path),
        n_warnings=len(result.warnings),
        undetermined=tuple(j.name for j in result.joints if not j.well_determined),
        seconds=seconds,
    )


def _failed(path: str, error: str, seconds: float | None = None) -> InputOutcome:
    message = " ".join(str(error).split())
    return InputOutcome(
        input=path, status="failed", error=message, rows=[failed_row(path, message)], seconds=seconds
    )


def _written(task: _Task, outcome: _Done | InputOutcome, outputs: dict[str, Any]) -> InputOutcome:
    """Write an identified input's result (and its sidecar) all or nothing; a failure fails the input."""
    if isinstance(outcome, InputOutcome):
        return outcome
    from .io import REMOVE, write_outputs

    sidecar = outputs[f"the sidecar of the result of {task.shown}"]
    contents: list[tuple[Any, Any]] = [(outputs[f"the result of {task.shown}"], outcome.json)]
    contents.append((sidecar, REMOVE if outcome.npz is None else outcome.npz))  # inline: an old one goes
    try:
        write_outputs(contents)
    except OutputError as error:
        return _failed(task.shown, str(error), outcome.summary.seconds)
    return outcome.summary


def _write_summary(outcomes: list[InputOutcome], outputs: dict[str, Any], inputs: Any) -> None:
    from .io import write_outputs
    from .io.summary import summary_csv_text
    from .report import fleet_html

    rows = [row for outcome in outcomes for row in outcome.rows]
    patterns = [inputs] if isinstance(inputs, str | os.PathLike) else list(inputs)
    title = "hardpoints fleet: " + ", ".join(os.fspath(p) for p in patterns)
    write_outputs(
        [
            (outputs["the summary"], summary_csv_text(rows)),
            (outputs["the fleet page"], fleet_html(rows, title=title)),
        ]
    )


# ---------------------------------------------------------------------------------- on the workers
@dataclass(frozen=True)
class _Task:
    """One input for a worker: what to read, how to identify it, what to name its result."""

    index: int
    shown: str
    absolute: str
    result_name: str
    result_path: str
    mechanism: Any  # a Mechanism (shared by every input) or the absolute path of the input's own
    options: IdentifyOptions


@dataclass(frozen=True)
class _Done:
    """What a worker returns for an identified input: the result's bytes and its summary."""

    json: bytes
    npz: bytes | None
    summary: InputOutcome


def identify_input(task: _Task) -> _Done | InputOutcome:
    """Identify one input on a worker: read it, identify it, make its JSON; never raises.

    The paths in the result's ``source``, its warnings and an error message are written as the
    run names the input (not the absolute path the worker read).
    """
    start = time.perf_counter()
    try:
        from .io import read_inputs, result_contents
        from .pipeline import identify

        with warnings.catch_warnings():
            if not os.environ.get("HARDPOINTS_DEBUG"):
                warnings.simplefilter(
                    "ignore", RuntimeWarning
                )  # as the CLI does: the result says what matters
            measurement, mechanism = read_inputs(
                task.absolute, task.mechanism, reference=task.options.reference
            )
            result = identify(measurement, mechanism, options=task.options)
        if result.source is not None:
            result.source = _as_shown(result.source, task)
        result.warnings = [_as_shown(w, task) for w in result.warnings]
        write_json, write_npz = result_contents(result, task.result_name)
        json_bytes = _bytes_of(write_json)
        npz_bytes = _bytes_of(write_npz) if callable(write_npz) else None  # None: inline (or REMOVE)
        seconds = time.perf_counter() - start
        return _Done(json_bytes, npz_bytes, _outcome(result, task.shown, "done", task.result_path, seconds))
    except HardpointsError as error:
        return _failed(task.shown, _as_shown(str(error), task), time.perf_counter() - start)
    except Exception as error:  # noqa: BLE001 - a bug in one input must not stop a fleet
        return _failed(
            task.shown,
            f"internal error: {type(error).__name__}: {_as_shown(str(error), task)} (a bug: please report "
            "it, with the input)",
            time.perf_counter() - start,
        )


def _as_shown(text: str, task: _Task) -> str:
    return text.replace(task.absolute, task.shown)


def _bytes_of(write: Callable[[Any], None]) -> bytes:
    buffer = _io.BytesIO()
    write(buffer)
    return buffer.getvalue()


# ---------------------------------------------------------------------------------- Dask
@contextlib.contextmanager
def _dask_client(distributed: Any, workers: int | None, scheduler: str | None, client: Any, n_tasks: int):
    """A client (and its number of workers): the caller's, one of a running scheduler, or local processes."""
    if client is not None:
        yield client, _n_workers(client)
        return
    if scheduler is not None:
        try:
            remote = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as error:
            raise BatchError(
                f"cannot connect to the Dask scheduler {scheduler}: {' '.join(str(error).split())}; is it "
                "running (dask scheduler, docs/batch.md)? Without --scheduler, the batch runs on local "
                "processes"
            ) from None
        try:
            if _n_workers(remote) == 0:
                try:
                    remote.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
                except (OSError, TimeoutError) as error:
                    raise BatchError(
                        f"the Dask scheduler {scheduler} has no workers ({type(error).__name__} after "
                        f"{CONNECT_TIMEOUT_S:.0f} s); start some with: dask worker {scheduler}"
                    ) from None
            yield remote, _n_workers(remote)
        finally:
            remote.close()
        return
    import logging

    import dask.config
    from dask.system import CPU_COUNT

    n = max(1, min(workers or CPU_COUNT, n_tasks))
    with dask.config.set(LOCAL_CONFIG):  # read as the scheduler, nannies and workers start
        cluster = distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address="127.0.0.1:0",  # no fixed port (a second run would warn), on this machine only
            silence_logs=logging.CRITICAL,  # a worker's log (a heartbeat missed at shutdown): not the user's
        )
    try:
        local = distributed.Client(cluster, set_as_default=False)
        try:
            yield local, n
        finally:
            local.close()
    finally:
        cluster.close()


def _n_workers(client: Any) -> int:
    return len(client.scheduler_info(n_workers=-1).get("workers", {}))


#: Dask's settings for the local cluster a batch starts (not for a scheduler or client of the
#: user's): its background work, made for the dashboard, off or rarer. Each worker's profiler samples
#: the task thread's stack every 10 ms, and every server (the scheduler, each nanny and worker) wakes
#: every 20 ms to time its event loop and every 0.5 s to read the system's counters: on a loaded
#: 2-core machine, 14-17 ms of a worker's CPU per input of 9 load cases beside the input's own 88-90
#: ms, 1.1-1.3 ms with these settings (docs/batch.md). Their work goes by the wall clock, so its share
#: grows with the load. And the workers keep the C library's own threshold for giving freed memory
#: back to the system, where Dask sets ``MALLOC_TRIM_THRESHOLD_=65536``: an input's many small numpy
#: arrays then cost 9.6-10.8 ms of system time instead of 5.4-5.6 (a ``MALLOC_TRIM_THRESHOLD_`` in the
#: environment is still what the workers get).
LOCAL_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}

#: Inputs per Dask task at most: a task costs the scheduler and the client some milliseconds, a few
#: times an input of 9 load cases, so small inputs go in chunks (benchmarks/bench_batch.py).
MAX_CHUNK = 16


def chunk_sizes(n_tasks: int, n_workers: int) -> list[int]:
    """Inputs per Dask task, in the order submitted: each chunk a quarter of the remaining inputs'
    share of a worker, between 1 and :data:`MAX_CHUNK` inputs.

    At least 4 tasks per worker (load balance, a moving progress bar); the chunks shrink towards the
    end, so that the last tasks are single inputs and no worker waits long for another's last chunk.
    The sizes add up to ``n_tasks``.
    """
    sizes = []
    remaining = n_tasks
    while remaining > 0:
        size = max(1, min(MAX_CHUNK, remaining // (4 * max(1, n_workers))))
        sizes.append(size)
        remaining -= size
    return sizes


def identify_chunk(tasks: list[_Task]) -> list[_Done | InputOutcome]:
    """:func:`identify_input` on each of ``tasks``, on one worker: one Dask task for several inputs."""
    return [identify_input(task) for task in tasks]


def _identified(
    distributed: Any,
    client: Any,
    tasks: list[_Task],
    progress: Callable[[int, int], None] | None,
    n_workers: int = 1,
) -> Iterator[tuple[_Task, _Done | InputOutcome]]:
    """Each task with what its worker returned, a chunk of them at a time as the chunks complete
    (submitted in order)."""
    sizes = chunk_sizes(len(tasks), n_workers)
    chunks = [tasks[end - size : end] for size, end in zip(sizes, itertools.accumulate(sizes))]
    futures = client.map(identify_chunk, chunks, pure=False)
    chunk_of = {future.key: chunk for future, chunk in zip(futures, chunks)}
    pending = {future.key: future for future in futures}
    completed = distributed.as_completed(futures, loop=client.loop)
    del futures
    total, count = len(tasks), 0
    if progress is not None:
        progress(0, total)
    try:
        for future in completed:
            chunk = chunk_of[future.key]
            try:
                outcomes = future.result()
            except Exception as error:  # noqa: BLE001 - a worker lost, a task that could not run
                failure = f"the Dask task failed: {type(error).__name__}: {error}"
                outcomes = [_failed(task.shown, failure) for task in chunk]
            del pending[future.key]
            future.release()
            for task, outcome in zip(chunk, outcomes):
                count += 1
                yield task, outcome
                if progress is not None:
                    progress(count, total)
    finally:
        if pending:  # interrupted: what is still queued or running is dropped
            with contextlib.suppress(Exception):
                client.cancel(list(pending.values()))
