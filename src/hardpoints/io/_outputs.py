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

A writer killed outright (``kill -9``, a crash, a power cut) cannot remove its temporary files:
they stay beside the outputs, hidden (``.result.json.<owner>.<random>.tmp``). Every later write
into the same folder removes those whose writer is gone (:func:`remove_leftovers`): the name
holds the writer's process id and start time, so a live writer's file, even a concurrent one,
is never touched.
"""

from __future__ import annotations

import binascii
import contextlib
import functools
import io
import os
import re
import signal
import stat
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from ..errors import OutputError

__all__ = [
    "REMOVE",
    "STDOUT",
    "OutputError",
    "OutputPath",
    "check_outputs",
    "remove_leftovers",
    "write_outputs",
]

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

    @property
    def file(self) -> Path:
        """The file that receives the bytes (:attr:`target`) of an output that is not standard output."""
        if self.target is None:
            raise ValueError(f"{self.label} is standard output, not a file")
        return self.target


def check_outputs(
    outputs: Mapping[str, PathLike | None],
    inputs: Mapping[str, PathLike | Sequence[PathLike] | None] | None = None,
    *,
    stdout: Iterable[str] = (),
    stdin: str | None = None,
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
    stdin : str, optional
        What the run reads from standard input (``"the measurement"``), if it does: when standard
        input is a file (``< marks.csv``), no output may be that file.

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
    read_from = _stdin_file() if stdin is not None else None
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
            if _same_file(output.file, path):
                raise OutputError(
                    f"{label} {output.path} is {what} {path}: hardpoints never writes over its inputs; "
                    "choose another output path"
                )
        if read_from is not None and _is_file(output.file, read_from):
            raise OutputError(
                f"{label} {output.path} is {stdin}, read from standard input: hardpoints never writes over "
                "its inputs; choose another output path"
            )
        for other in checked.values():
            if not other.is_stdout and _same_file(output.file, other.file):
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


def _stdin_file() -> os.stat_result | None:
    """The file standard input reads, when it is a regular file (``< marks.csv``), else None."""
    try:
        info = os.fstat(sys.stdin.fileno())
    except (AttributeError, OSError, ValueError):  # no stdin, or a stream with no file (a test's)
        return None
    return info if stat.S_ISREG(info.st_mode) else None


def _is_file(path: Path, info: os.stat_result) -> bool:
    try:
        here = os.stat(path)
    except OSError:  # it does not exist (yet)
        return False
    return (here.st_dev, here.st_ino) == (info.st_dev, info.st_ino)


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
            for folder in dict.fromkeys(output.file.parent for output, _ in files):
                remove_leftovers(folder)
            for output, data in files:
                temporaries.append((output, _write_temporary(output, data)))
            with _signals_deferred():
                for output, temporary in temporaries:
                    replaced.append((output.file, _backup(output)))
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
    target = output.file
    try:
        fd, temporary = tempfile.mkstemp(prefix=_hidden_prefix(target), suffix=".tmp", dir=target.parent)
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
    target = output.file
    if not target.exists():
        return None
    for attempt in range(100):
        backup = str(target.parent / f"{_hidden_prefix(target)}{attempt}.bak")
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
        os.replace(temporary, output.file)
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


# ---------------------------------------------------------------------- leftovers of killed writers
#: A leftover whose writer cannot be checked (another machine, container, boot or user, or no
#: ``/proc``) is removed once this old (seconds since it was last written): no write lasts a day.
STALE_AFTER_S = 86400.0
#: The space of a writer that cannot be checked by process id (no ``/proc``).
_UNKNOWN_SPACE = "0" * 8
#: At most this many bytes of the target's name go into a temporary name (a file name holds 255).
_NAME_BYTES = 96
#: Our temporary files and backups: ``.<name>.<space>.<pid>.<start>.<mkstemp's 8 characters>.tmp``
#: and ``.<name>.<space>.<pid>.<start>.<attempt>.bak`` (see :func:`_owner`).
_LEFTOVER = re.compile(
    r"\.(?s:.*)\.(?P<space>[0-9a-f]{8})\.(?P<pid>[1-9][0-9]{0,9})\.(?P<start>[0-9]{1,20})\."
    r"(?:[a-z0-9_]{8}\.tmp|[0-9]{1,2}\.bak)"
)


def remove_leftovers(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files and backups that killed writers left in ``folder``.

    Only names of this module's pattern (``.<name>.<space>.<pid>.<start>.<random>.tmp`` and
    ``...<attempt>.bak``) are considered, and only regular files. One is removed when its writer
    is gone: on Linux, when it was written on this machine's current boot, in this PID namespace,
    by this user, and process ``pid`` no longer exists or started at another time than ``start``
    (its id was reused). Any other (written elsewhere, or where there is no ``/proc``) is removed
    once older than :data:`STALE_AFTER_S` (a day). A live writer's files, this process's included,
    are never touched. Nothing here raises: a file that cannot be read or removed is left.

    Parameters
    ----------
    folder : path
        The folder about to be written into.

    Returns
    -------
    list of Path
        The files removed.
    """
    removed: list[Path] = []
    now = time.time()
    try:
        with os.scandir(folder) as entries:
            candidates = [
                (entry, _LEFTOVER.fullmatch(entry.name)) for entry in entries if entry.name[0] == "."
            ]
    except OSError:
        return removed
    for entry, match in candidates:
        if match is None:
            continue
        try:
            info = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        if stat.S_ISREG(info.st_mode) and _is_stale(match, info, now):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def _is_stale(match: re.Match[str], info: os.stat_result, now: float) -> bool:
    """Whether the writer of a leftover (its name's ``match``, its ``stat``) is gone."""
    space, pid, start = match["space"], int(match["pid"]), match["start"]
    checkable = space == _space() != _UNKNOWN_SPACE and info.st_uid == _uid()
    if checkable:
        running = _start_time(pid)
        if running is not None:
            return running != start  # "" (no such process) or another process with the same id
    return now - info.st_mtime > STALE_AFTER_S


def _hidden_prefix(target: Path) -> str:
    """The start of the name of a temporary file or backup of ``target``: ``.<name>.<owner>.``."""
    name = target.name.encode("utf-8", "surrogateescape")[:_NAME_BYTES].decode("utf-8", "ignore")
    return f".{name}.{_owner()}."


def _owner() -> str:
    """This process as a writer: ``<space>.<pid>.<start>``.

    ``space`` (8 hex digits) names where a process id means this process: this boot of this
    machine (``/proc/sys/kernel/random/boot_id``) and this PID namespace (a container);
    ``start`` is the process's start time (clock ticks after boot, ``/proc/<pid>/stat``), which
    tells it from a later process given the same id. Without ``/proc``: ``00000000.<pid>.0``.
    """
    pid = os.getpid()
    start = _start_time(pid) if _space() != _UNKNOWN_SPACE else None
    return f"{_space()}.{pid}.{start or 0}"


@functools.cache
def _space() -> str:
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
        namespace = os.readlink("/proc/self/ns/pid")
    except (OSError, ValueError):
        return _UNKNOWN_SPACE
    # CRC-32, not a cryptographic hash: the name needs 32 bits that differ between spaces, not
    # secrecy, and importing hashlib (OpenSSL) cost 5-10 ms of every start that writes a file.
    space = f"{binascii.crc32(f'{boot} {namespace}'.encode()):08x}"
    return "00000001" if space == _UNKNOWN_SPACE else space


def _start_time(pid: int) -> str | None:
    """The start time of process ``pid`` (``/proc/<pid>/stat``, field 22); ``""`` if there is no such
    process (or only a zombie: it has ended), None if that cannot be told."""
    try:
        data = Path(f"/proc/{pid}/stat").read_bytes()
    except FileNotFoundError:
        return ""
    except (OSError, ValueError):
        return None
    fields = data[data.rfind(b")") + 1 :].split()  # the name, in brackets, may hold spaces
    if len(fields) < 20 or not fields[19].isdigit():
        return None
    if fields[0] in (b"Z", b"X"):  # ended, not yet reaped by its parent
        return ""
    return fields[19].decode("ascii")


def _uid() -> int | None:
    return os.getuid() if hasattr(os, "getuid") else None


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
