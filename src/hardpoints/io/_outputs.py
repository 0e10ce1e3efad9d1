"""The outputs of one run: checked before any work, then written completely or not at all.

Every command that writes follows two steps:

1. :func:`check_outputs`, before any work: every output path is resolved and refused, with one
   line naming it, when it is empty, when its folder does not exist, when it exists and is not
   a regular file (a folder, a device such as ``/dev/null``, a FIFO, a socket), when it is the
   same file as an input (same resolved path, or ``os.path.samefile`` for hard links) or as
   another output. A symbolic link is followed: its target is written and the link stays.
   ``-`` stands for standard output where the caller allows it.
2. :func:`write_outputs`, at the end: every file is written to a temporary file beside its
   target, then all are renamed over their targets. On any failure, SIGINT or SIGTERM, the
   temporaries are removed and every target is left as it was, including those already
   renamed (they are restored from hard-link backups), so a run leaves either its whole set
   of outputs or none. Error messages name the user's paths, never a temporary file. An
   output whose content is :data:`REMOVE` is deleted with the renames (and restored likewise):
   a file that must not outlive the others (an older sidecar beside a result written inline).
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import stat
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from ..errors import OutputError

__all__ = ["REMOVE", "STDOUT", "OutputError", "OutputPath", "check_outputs", "write_outputs"]

#: The path that stands for standard output, where a command allows it.
STDOUT = "-"

PathLike = str | os.PathLike[str]
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


@dataclass(frozen=True)
class OutputPath:
    """One checked output.

    Attributes
    ----------
    label : str
        How messages name it: the option (``--csv``) or what it is (``the truth file``).
    path : Path
        The path as the user gave it; messages use it.
    target : Path or None
        The file that receives the bytes (symbolic links followed); None for standard output.
    """

    label: str
    path: Path
    target: Path | None

    @property
    def is_stdout(self) -> bool:
        """True when this output goes to standard output (``-``)."""
        return self.target is None


def check_outputs(
    outputs: Mapping[str, PathLike | None],
    inputs: Mapping[str, PathLike | Sequence[PathLike] | None] | None = None,
    *,
    stdout: Iterable[str] = (),
) -> dict[str, OutputPath]:
    """Check the outputs of a run before any work is done.

    Parameters
    ----------
    outputs : dict of str to path or None
        Label (``"--output"``) -> path; None entries are skipped.
    inputs : dict of str to path, sequence of paths or None, optional
        What each input is (``"the measurement file"``) -> its path(s): no output may be one of them.
    stdout : iterable of str
        Labels of the outputs that may be ``-`` (standard output); at most one output may be.

    Returns
    -------
    dict of str to OutputPath
        The outputs given, in order.

    Raises
    ------
    OutputError
        One line naming the path (and the input or output it collides with) and what to do.
    """
    allowed = set(stdout)
    named_inputs = [
        (what, Path(item))
        for what, value in (inputs or {}).items()
        if value is not None
        for item in ([value] if isinstance(value, str | os.PathLike) else value)
    ]
    checked: dict[str, OutputPath] = {}
    for label, raw in outputs.items():
        if raw is None:
            continue
        text = os.fspath(raw)
        if not text.strip():
            raise OutputError(f"{label} '{text}': an empty path; give a file name")
        if text == STDOUT:
            if label not in allowed:
                raise OutputError(
                    f"{label} -: standard output is not available for this output; give a file name"
                )
            earlier = next((o for o in checked.values() if o.is_stdout), None)
            if earlier is not None:
                raise OutputError(
                    f"{earlier.label} and {label} both write to standard output (-); give one a file name"
                )
            checked[label] = OutputPath(label, Path(text), None)
            continue
        output = OutputPath(label, Path(text), _target(Path(text)))
        for what, path in named_inputs:
            if _same_file(output.target, path):
                raise OutputError(
                    f"{label} {output.path} is {what} {path}: hardpoints never writes over its inputs; "
                    "choose another output path"
                )
        for other in checked.values():
            if not other.is_stdout and _same_file(output.target, other.target):
                raise OutputError(
                    f"{other.label} {other.path} and {label} {output.path} are the same file; give each "
                    "output its own path"
                )
        checked[label] = output
    return checked


def _target(path: Path) -> Path:
    """The file a write to ``path`` replaces: symbolic links followed, its folder checked."""
    target = Path(os.path.realpath(path))
    folder = target.parent
    shown = path.parent if str(path.parent) not in ("", ".") and not path.is_symlink() else folder
    if not folder.exists():
        raise OutputError(f"cannot write {path}: no such folder '{shown}'; create it first")
    if not folder.is_dir():
        raise OutputError(f"cannot write {path}: '{shown}' is not a folder")
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as error:
        raise OutputError(f"cannot write {path}: {error.strerror or error}") from None
    if mode is not None:
        for test, kind in _KINDS:
            if test(mode):
                hint = "name a file in it" if kind == "a folder" else "hardpoints writes regular files only"
                raise OutputError(f"cannot write {path}: it is {kind}, not a regular file; {hint}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write {path}: no permission to write in the folder '{shown}'")
    return target


def _same_file(a: Path, b: Path) -> bool:
    if Path(os.path.realpath(b)) == a:
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return False


class _Remove:
    def __repr__(self) -> str:
        return "REMOVE"

    def __reduce__(self) -> str:
        return "REMOVE"  # unpickled as this module's REMOVE: one object in every process


#: The content of an output to delete (if it exists), all or nothing with the others.
REMOVE = _Remove()
Content = str | bytes | Callable[[BinaryIO], None] | _Remove


def write_outputs(contents: Iterable[tuple[OutputPath, Content]]) -> None:
    """Write every output, all or nothing (see the module docstring).

    Parameters
    ----------
    contents : iterable of (OutputPath, str, bytes, callable or REMOVE)
        Each checked output with its content: text (written as UTF-8), bytes, a function
        ``write(handle)`` that writes the bytes to a binary file handle (a large file streamed,
        never held whole in memory), or :data:`REMOVE` (the file is deleted, if it exists).

    Raises
    ------
    OutputError
        A file could not be written (the message names the user's path); every target is then
        as it was before the call.
    """
    items = [(output, data.encode("utf-8") if isinstance(data, str) else data) for output, data in contents]
    removed = [(o, o.target) for o, d in items if isinstance(d, _Remove) and o.target is not None]
    files = [(o, d) for o, d in items if not o.is_stdout and not isinstance(d, _Remove)]
    to_stdout = [d for o, d in items if o.is_stdout and not isinstance(d, _Remove)]
    temporaries: list[tuple[OutputPath, str]] = []
    replaced: list[tuple[Path, str | None]] = []  # (target, its backup or None if it did not exist)
    committed = False
    with _terminate_raises():
        try:
            for output, data in files:
                temporaries.append((output, _write_temporary(output, data)))
            with _signals_deferred():
                for output, temporary in temporaries:
                    replaced.append((output.target, _backup(output)))
                    _rename(temporary, output)
                for output, target in removed:
                    if os.path.lexists(target):
                        replaced.append((target, _backup(output)))
                        _remove(output, target)
            for data in to_stdout:
                _write_stdout(data)
            committed = True
        finally:
            with _signals_deferred():
                if not committed:
                    _roll_back(replaced)
                for _, temporary in temporaries:
                    with contextlib.suppress(OSError):
                        os.unlink(temporary)
                for _, backup in replaced:
                    if backup is not None:
                        with contextlib.suppress(OSError):
                            os.unlink(backup)


def _write_temporary(output: OutputPath, data: bytes | Callable[[BinaryIO], None]) -> str:
    target = output.target
    try:
        fd, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as error:
        raise OutputError(f"cannot write {output.path}: {_reason(error)}") from None
    try:
        with os.fdopen(fd, "wb") as handle:
            _write_to(handle, data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, _mode_for(target))
    except BaseException as error:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        if isinstance(error, OSError):
            raise OutputError(f"cannot write {output.path}: {_reason(error)}") from None
        raise
    return temporary


def _write_to(handle: BinaryIO, data: bytes | Callable[[BinaryIO], None]) -> None:
    if callable(data):
        data(handle)
    else:
        handle.write(data)


def _mode_for(target: Path) -> int:
    """Permissions of the file written: those of the file it replaces, else the umask's default."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _backup(output: OutputPath) -> str | None:
    """A hard link to the file about to be replaced (to restore it), or None if there is none."""
    target = output.target
    if not target.exists():
        return None
    for attempt in range(100):
        backup = str(target.parent / f".{target.name}.{os.getpid()}.{attempt}.bak")
        try:
            os.link(target, backup)
            return backup
        except FileExistsError:
            continue
        except OSError as error:
            raise OutputError(
                f"cannot write {output.path}: cannot keep the earlier file while writing ({_reason(error)})"
            ) from None
    raise OutputError(f"cannot write {output.path}: too many stale backup files beside it")


def _rename(temporary: str, output: OutputPath) -> None:
    try:
        os.replace(temporary, output.target)
    except OSError as error:
        raise OutputError(f"cannot write {output.path}: {_reason(error)}") from None


def _remove(output: OutputPath, target: Path) -> None:
    try:
        os.unlink(target)
    except FileNotFoundError:
        pass
    except OSError as error:
        raise OutputError(f"cannot remove {output.path}: {_reason(error)}") from None


def _roll_back(replaced: list[tuple[Path, str | None]]) -> None:
    for target, backup in reversed(replaced):
        with contextlib.suppress(OSError):
            if backup is None:
                os.unlink(target)
            else:
                os.replace(backup, target)


def _write_stdout(data: bytes | Callable[[BinaryIO], None]) -> None:
    stream = getattr(sys.stdout, "buffer", None)
    if stream is None:  # a text stream without a buffer (a test's capture)
        buffer = io.BytesIO()
        _write_to(buffer, data)
        sys.stdout.write(buffer.getvalue().decode("utf-8"))
        sys.stdout.flush()
        return
    try:
        sys.stdout.flush()
        _write_to(stream, data)
        stream.flush()
    except OSError as error:
        raise OutputError(f"cannot write to standard output: {_reason(error)}") from None


def _reason(error: OSError) -> str:
    return error.strerror or str(error)


@contextlib.contextmanager
def _terminate_raises() -> Iterator[None]:
    """While writing, SIGTERM raises KeyboardInterrupt (so the clean-up runs) instead of killing.

    Only where SIGTERM still has its default action: a program with its own handler keeps it.
    """

    def terminate(signum, frame):
        raise KeyboardInterrupt

    previous = None
    if threading.current_thread() is threading.main_thread():
        with contextlib.suppress(ValueError, OSError):  # signals are not available here
            if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
                previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM during the renames (microseconds); they arrive right after."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
