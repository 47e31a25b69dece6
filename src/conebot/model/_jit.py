"""The one compiled-kernel tool of conebot: numba, imported on a kernel's first call.

``import numba`` costs ≈0.7 s, so no module imports it at import time: a kernel is compiled
(or loaded from ``cache=True``'s on-disk cache) when it is first called, and the command-line
paths that never call a kernel never import numba. One implementation per kernel, no
pure-Python twin; with ``NUMBA_DISABLE_JIT=1`` every kernel runs its Python source. A kernel
may call other kernels by their module-level names, bound to their compiled forms; the cached
name of a caller carries a hash of its callees' source files, since numba's cache checks only
the caller's own file.

Why numba, and the rules in full: ``docs/internals.md``, "Compiled kernels".
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import types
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
    flags = a.flags  # a new object at each access: once (the live SSM tick calls this thrice)
    if flags.c_contiguous and flags.writeable:
        return a
    return np.array(a, dtype=dtype, order="C")


def kernel(fn: F) -> F:
    """Decorate a scalar-loop function as a compiled kernel (numba ``njit``, cached).

    The function must use only what numba compiles in nopython mode (math, loops, numpy
    arrays indexed element by element); it may call other kernels by their module-level
    names (see the module docstring). numba is imported and the function compiled, or loaded
    from the on-disk cache, on the first call.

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

            compiled = numba.njit(cache=True, nogil=True)(_bind_callees(fn))
        return compiled

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        return (compiled or dispatcher())(*args)

    call.dispatcher = dispatcher  # type: ignore[attr-defined]  # the numba dispatcher (tests)
    return call  # type: ignore[return-value]


def python_source(k: F) -> F:
    """A kernel's own Python function (``__wrapped__``), for a one-shot caller that must not
    import numba (a command-line path): the same source, run by the interpreter. Only for
    kernels that call no other kernel (those would compile their callees)."""
    fn: F = k.__wrapped__  # type: ignore[attr-defined]
    if _callees(fn):
        raise TypeError(f"{fn.__name__} calls other kernels: its Python source would compile them")
    return fn


def _callees(fn: Callable[..., Any]) -> dict[str, Any]:
    """The kernels ``fn`` calls by module-level name: {name: kernel wrapper} (not itself: a
    kernel may not call itself, nor kernels that call it back)."""
    g = fn.__globals__
    return {
        n: g[n]
        for n in fn.__code__.co_names
        if hasattr(g.get(n), "dispatcher") and g[n].__wrapped__ is not fn
    }


def _bind_callees(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` itself, or (when it calls kernels) a copy whose globals bind each callee's name to
    the callee's compiled form, named with a hash of the callees' source files (the cache key
    numba's own staleness check does not cover)."""
    callees = _callees(fn)
    if not callees:
        return fn
    seen: set[Callable[..., Any]] = set()
    todo = [c.__wrapped__ for c in callees.values()]
    while todo:  # every callee, and every callee's callee
        k = todo.pop()
        if k not in seen:
            seen.add(k)
            todo += [c.__wrapped__ for c in _callees(k).values()]
    files = {inspect.getfile(k) for k in seen}  # the files they are defined in
    digest = hashlib.sha1()
    for path in sorted(files):
        with open(path, "rb") as f:
            digest.update(f.read())
    bound = types.FunctionType(
        fn.__code__,
        {**fn.__globals__, **{n: k.dispatcher() for n, k in callees.items()}},
        fn.__name__,
        fn.__defaults__,
        fn.__closure__,
    )
    bound.__qualname__ = f"{fn.__qualname__}_{digest.hexdigest()[:12]}"
    bound.__module__ = fn.__module__
    return bound


def compiled(fn: Callable[..., Any]) -> Callable[..., Any]:
    """What runs the kernel ``fn`` without :func:`kernel`'s wrapper: its numba dispatcher
    (numba imported and the kernel compiled or loaded now), or ``fn`` itself when it is not a
    kernel (a test's Python twin).

    For a caller that calls one kernel many times with many arguments (the live SSM tick: 19):
    the wrapper's repacking of them costs ~1 µs a call, as much as the kernel's own work.
    """
    dispatcher = getattr(fn, "dispatcher", None)
    return fn if dispatcher is None else dispatcher()
