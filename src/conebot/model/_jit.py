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

F = TypeVar("F", bound=Callable[..., Any])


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
    compiled: Callable[..., Any] | None = None

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        nonlocal compiled
        if compiled is None:
            import numba  # type: ignore[import-untyped]

            compiled = numba.njit(cache=True, nogil=True)(fn)
        return compiled(*args)

    return call  # type: ignore[return-value]
