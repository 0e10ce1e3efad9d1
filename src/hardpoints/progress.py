"""Progress bars for long work (Monte Carlo runs, simulation sweeps), shown only where a person looks.

A bar is drawn on stderr when it is a terminal and the caller has not asked for quiet; otherwise
nothing is printed at all, so pipes, files, CI logs and ``--quiet`` stay clean. ``rich`` is
imported only when a bar is actually drawn, so importing this module costs nothing.

Example
-------
>>> from hardpoints.progress import track
>>> total = 0
>>> for k in track(range(1000), description="Monte Carlo", enabled=True):
...     total += k
>>> total
499500

Where the work is not a loop over items (a vectorised batch), use :func:`progress_bar`::

    with progress_bar(total=n_draws, description="Monte Carlo") as bar:
        for batch in batches:
            ...
            bar.advance(len(batch))

For a library function that reports ``progress(done, total)`` itself (``identify(...,
progress=...)``), :func:`progress_callback` gives the callable::

    with progress_callback("Monte Carlo draws", enabled=not quiet) as report:
        result = identify(measurement, mechanism, monte_carlo=1000, progress=report)
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Iterator, Sized
from contextlib import contextmanager
from typing import IO, Any, TypeVar

__all__ = ["ProgressBar", "progress_bar", "progress_callback", "show_progress", "track"]

T = TypeVar("T")


def show_progress(enabled: bool = True, stream: IO[str] | None = None) -> bool:
    """Whether a bar would be drawn: ``enabled`` and ``stream`` (default stderr) is a terminal.

    Parameters
    ----------
    enabled : bool
        False for ``--quiet`` (or any caller that wants no bar).
    stream : text stream, optional
        Where the bar would go; default ``sys.stderr`` (looked up at call time).
    """
    if not enabled:
        return False
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (OSError, ValueError):  # a closed or detached stream
        return False


class ProgressBar:
    """A handle on one bar: ``advance(n)`` moves it; a no-op when no bar is shown.

    Made by :func:`progress_bar`; not meant to be built directly.
    """

    def __init__(self, progress: Any = None, task: Any = None) -> None:
        self._progress = progress
        self._task = task

    @property
    def shown(self) -> bool:
        """True when a bar is drawn on the terminal."""
        return self._progress is not None

    def advance(self, steps: float = 1) -> None:
        """Move the bar forward by ``steps`` items."""
        if self._progress is not None:
            self._progress.advance(self._task, steps)

    def update(self, done: float, total: float | None = None) -> None:
        """Set the bar to ``done`` items (of ``total``, when given: it may be learnt late)."""
        if self._progress is not None:
            self._progress.update(self._task, completed=done, **({} if total is None else {"total": total}))


@contextmanager
def progress_bar(
    total: float | None,
    description: str = "Working",
    *,
    enabled: bool = True,
    stream: IO[str] | None = None,
) -> Iterator[ProgressBar]:
    """A context manager yielding a :class:`ProgressBar`, drawn only on a terminal.

    Parameters
    ----------
    total : float or None
        Number of items when known; None draws a bar that pulses without an end.
    description : str
        Text before the bar.
    enabled : bool
        False draws nothing (``--quiet``).
    stream : text stream, optional
        Where the bar goes; default ``sys.stderr``. Drawn only if it is a terminal.

    Yields
    ------
    ProgressBar
        Call ``advance(n)`` on it as work is done. The bar disappears when the block ends,
        normally or by an exception.
    """
    if not show_progress(enabled, stream):
        yield ProgressBar()
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    console = Console(file=sys.stderr if stream is None else stream, force_terminal=True)
    columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn()]
    with Progress(
        *columns, console=console, transient=True, redirect_stdout=False, redirect_stderr=False
    ) as p:
        yield ProgressBar(p, p.add_task(description, total=total))


@contextmanager
def progress_callback(
    description: str = "Working", *, enabled: bool = True, stream: IO[str] | None = None
) -> Iterator[Callable[[float, float], None]]:
    """A context manager yielding ``report(done, total)`` for work that reports its own progress.

    Parameters
    ----------
    description : str
        Text before the bar.
    enabled : bool
        False draws nothing (``--quiet``).
    stream : text stream, optional
        Where the bar goes; default ``sys.stderr``. Drawn only if it is a terminal.

    Yields
    ------
    callable
        ``report(done, total)``: pass it as ``progress=`` to ``identify`` (or any function
        that calls it as its work completes). A no-op where no bar is shown.
    """
    with progress_bar(None, description, enabled=enabled, stream=stream) as bar:
        yield bar.update


def track(
    iterable: Iterable[T],
    total: float | None = None,
    description: str = "Working",
    enabled: bool = True,
    *,
    stream: IO[str] | None = None,
) -> Iterator[T]:
    """Yield the items of ``iterable``, drawing a progress bar on a terminal as they are consumed.

    Parameters
    ----------
    iterable : iterable
        The work items; each is yielded unchanged.
    total : float, optional
        Number of items; default ``len(iterable)`` when it has one, else a bar without an end.
    description : str
        Text before the bar.
    enabled : bool
        False draws nothing (``--quiet``).
    stream : text stream, optional
        Where the bar goes; default ``sys.stderr``. Drawn only if it is a terminal.

    Yields
    ------
    The items of ``iterable``, in order.
    """
    if total is None and isinstance(iterable, Sized):  # Sized: it has a __len__
        total = len(iterable)
    with progress_bar(total, description, enabled=enabled, stream=stream) as bar:
        for item in iterable:
            yield item
            bar.advance(1)
