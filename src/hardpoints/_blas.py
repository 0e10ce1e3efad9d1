"""BLAS on one thread around the hot paths (issue 20).

The hot paths multiply tall, thin matrices (a row or three per load case, a few columns) and take
the singular values of such matrices. OpenBLAS splits those over its threads, and the threads'
start and their waiting cost more than they save: on 2 cores ``identify`` at 2 000 load cases
took 3.4x as long on BLAS's default threads as on one, and 1.15x at 100 000 even once its tallest
products were written as ``einsum``. :func:`hardpoints.identify` and :func:`hardpoints.fit.fit` (whose
iterations factor matrices of about 100 x 100: an ``eigh`` took 81 ms on the default threads of a
loaded 2-core machine against 1.4 ms on one) run with BLAS on one thread (:mod:`threadpoolctl`,
imported on the first call); the caller's setting is restored after, exceptions included.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])


def _controller() -> Any:
    """A controller of the loaded BLAS libraries, found again whenever a module was imported since
    the last search (an extension may bring its own BLAS: scipy's, imported after the first
    identification, was left on its threads)."""
    return _controller_of(len(sys.modules))


@functools.lru_cache(maxsize=1)
def _controller_of(n_modules: int) -> Any:
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()  # the loaded libraries, found (about 1 ms)


def one_blas_thread(function: F) -> F:
    """``function`` run with BLAS limited to one thread (about 15 us a call)."""

    @functools.wraps(function)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with _controller().limit(limits=1, user_api="blas"):
            return function(*args, **kwargs)

    return cast(F, wrapper)
