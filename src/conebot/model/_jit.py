"""The one compiled-kernel tool of conebot: numba, imported on a kernel's first call.

Why numba (and not Cython): the package stays pure Python (no compiler at install, no
platform wheels, no build step in CI), a kernel is ordinary Python next to the code that
uses it, and ``cache=True`` stores the machine code beside the source, so only the very first
call on a machine compiles (≈1 s per kernel); later processes load it in milliseconds.
``import numba`` itself costs ≈0.7 s, so no module imports it at import time: a kernel is
compiled (or loaded from the cache) when it is first called, and the command-line paths
that never call a kernel (``conebot --help``, ``conebot order``) never import numba.

Kernels are used only where numpy cannot get there: scalar loops whose per-call numpy
overhead dominates (one SSM separation, an LM solve per target). One implementation per
kernel: there is no pure-Python twin to keep in sync.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

F = TypeVar("F", bound=Callable[..., Any])


def c_array(x: Any, dtype: type = np.float64) -> Any:
    """x as a writeable C-contiguous array of dtype, copied only when it is not one already.

    numba compiles one specialisation per argument layout: a read-only or strided input
    (an ``IkSolution.q``, a column slice) would otherwise compile the kernel again, for
    seconds, in the middle of a run. Every kernel input goes through this; outputs are
    allocated C-contiguous by their callers.
    """
    a: Any = np.asarray(x, dtype=dtype)
    if a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=dtype, order="C")


def kernel(fn: F) -> F:
    """Decorate a scalar-loop function as a compiled kernel (numba ``njit``, cached).

    The function must use only what numba compiles in nopython mode (math, loops, numpy
    arrays indexed element by element) and call no other kernel. numba is imported and the
    function compiled, or loaded from the on-disk cache, on the first call.

    Args:
        fn: The kernel's Python source.

    Returns:
        A callable with the same signature that runs the compiled kernel.
    """
    compiled: Any = None

    def dispatcher() -> Any:
        nonlocal compiled
        if compiled is None:
            import numba  # type: ignore[import-untyped]

            compiled = numba.njit(cache=True, nogil=True)(fn)
        return compiled

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        return (compiled or dispatcher())(*args)

    call.dispatcher = dispatcher  # type: ignore[attr-defined]  # the numba dispatcher (tests)
    return call  # type: ignore[return-value]
