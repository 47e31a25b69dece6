"""One execution layer for every sweep: any :class:`concurrent.futures.Executor`, same results.

A sweep is a list of independent tasks ``fn(item)``; :func:`run_tasks` submits them to an
executor (serially in this process when it is None), at most a bounded number in flight, and
yields ``(index, result)`` as each finishes. Results depend only on their item, never on which
process ran it or in what order, so a sweep gives the same bits serially, in a local process
pool and on a Dask cluster. Randomness comes from :func:`scenario_seeds`
(``numpy.random.SeedSequence(seed).spawn(n)``): scenario i always gets the same stream.

Dask (the optional extra ``cluster``) is imported only by :func:`dask_executor`. A worker that
dies mid-sweep is handled by Dask itself: its tasks are run again on another worker, and, the
tasks being pure functions of their items, the results are the same.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from conebot.errors import ConebotError, InputError

T = TypeVar("T")
R = TypeVar("R")

DASK_TIMEOUT_S = 10.0
"""How long :func:`dask_executor` waits for a scheduler before giving up [s]."""
IN_FLIGHT_PER_WORKER = 4
"""Tasks kept submitted per worker: enough to keep each busy, few enough to stop fast."""


class ClusterError(ConebotError):
    """A cluster cannot be reached or used (address, timeout, missing extra)."""


@dataclass
class Runner:
    """An executor and how many workers it has (for the in-flight window), closed by the owner.

    Attributes:
        executor: Where the tasks run; None: serially in this process.
        workers: Number of workers (1 for serial).
        name: What it is, for reports ("serial", "process pool ×2", "dask tcp://…").
        close: Called by :meth:`shutdown` (stops a pool, closes a Dask client).
    """

    executor: cf.Executor | None
    workers: int
    name: str
    close: Callable[[], None] | None = None

    def shutdown(self) -> None:
        """Release the executor (cancel what is still queued)."""
        if self.close is not None:
            self.close()


def serial_runner() -> Runner:
    """Tasks run one after another in this process (the reference for bit-identical results)."""
    return Runner(None, 1, "serial")


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the parent, which cancels the sweep and keeps its results."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_runner(workers: int | None = None) -> Runner:
    """A local :class:`~concurrent.futures.ProcessPoolExecutor` (default: all cores)."""
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise InputError.invalid("workers", n, "an integer ≥ 1")
    pool = cf.ProcessPoolExecutor(max_workers=n, initializer=_ignore_sigint)

    def close() -> None:
        pool.shutdown(wait=True, cancel_futures=True)

    return Runner(pool, n, f"process pool ×{n}", close)


def dask_executor(address: str, timeout_s: float = DASK_TIMEOUT_S) -> Runner:
    """A Dask distributed cluster: ``"local"`` starts one on this machine, else a scheduler
    address (``tcp://host:port``).

    Raises:
        ClusterError: Dask is not installed (the ``cluster`` extra), or no scheduler answered
            at ``address`` within ``timeout_s``.
    """
    try:
        import distributed
    except ImportError:
        raise ClusterError(
            "Dask is not installed; install the extra: pip install 'conebot[cluster]'"
        ) from None
    dist: Any = distributed  # untyped: called through Any
    cluster: Any = None
    try:
        if address == "local":
            cluster = dist.LocalCluster(
                n_workers=os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            client = dist.Client(cluster, timeout=timeout_s)
        else:
            client = dist.Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        if cluster is not None:
            cluster.close()
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ClusterError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout_s:g} s ({why})"
        ) from None
    n = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))

    def close() -> None:
        client.close()
        if cluster is not None:
            cluster.close()

    return Runner(client.get_executor(pure=False), n, f"dask {address} ×{n}", close)


def scenario_seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    """``SeedSequence(seed).spawn(n)``: one independent stream per scenario.

    Raises:
        InputError: When ``n`` ≤ 0 or ``seed`` < 0.

    Example:
        >>> a, b = scenario_seeds(7, 2)
        >>> a.spawn_key, b.spawn_key
        ((0,), (1,))
    """
    if n <= 0:
        raise InputError.invalid("scenarios", n, "an integer ≥ 1")
    if seed < 0:
        raise InputError.invalid("seed", seed, "an integer ≥ 0")
    return list(np.random.SeedSequence(seed).spawn(n))


def run_tasks(
    fn: Callable[[T], R], items: Sequence[T], runner: Runner | None = None
) -> Iterator[tuple[int, R]]:
    """Run ``fn`` on every item; yield ``(index, result)`` as each one finishes.

    At most ``IN_FLIGHT_PER_WORKER × workers`` tasks are submitted at once; when the caller
    stops iterating (an error, Ctrl-C) what was not started is cancelled. ``fn`` must be a
    module-level function and the items picklable (they travel to other processes).

    Args:
        fn: The task.
        items: Its inputs.
        runner: Where to run (default: serially in this process).
    """
    if runner is None or runner.executor is None:
        for i, item in enumerate(items):
            yield i, fn(item)
        return
    ex = runner.executor
    window = max(1, IN_FLIGHT_PER_WORKER * runner.workers)
    pending: dict[cf.Future[R], int] = {}
    nxt = 0
    try:
        while nxt < len(items) or pending:
            while nxt < len(items) and len(pending) < window:
                pending[ex.submit(fn, items[nxt])] = nxt
                nxt += 1
            done, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                yield i, fut.result()
    finally:
        for fut in pending:
            fut.cancel()


def chunks(n: int, size: int) -> list[range]:
    """Consecutive index ranges of at most ``size`` covering ``range(n)``.

    Example:
        >>> chunks(5, 2)
        [range(0, 2), range(2, 4), range(4, 5)]
    """
    return [range(i, min(n, i + size)) for i in range(0, n, max(1, size))]


def collect(
    it: Iterator[tuple[int, Any]], n: int, on_done: Callable[[int], None] | None = None
) -> list[Any]:
    """Gather ``(index, result)`` pairs into a list of length n (None where not finished).

    Ctrl-C (KeyboardInterrupt) while gathering raises :class:`Interrupted` carrying what had
    finished, so a caller can write partial results.
    """
    out: list[Any] = [None] * n
    try:
        for i, r in it:
            out[i] = r
            if on_done is not None:
                on_done(1)
    except KeyboardInterrupt:
        close = getattr(it, "close", None)
        if close is not None:
            close()
        raise Interrupted(out) from None
    return out


class Interrupted(ConebotError):  # noqa: N818 (a stop, not a fault)
    """A sweep stopped by Ctrl-C; ``partial`` holds the finished task results (None
    elsewhere) and ``result`` the sweep's own partial result object, where it makes one."""

    def __init__(self, partial: list[Any], result: Any = None) -> None:
        done = sum(r is not None for r in partial)
        super().__init__(f"interrupted after {done} of {len(partial)} tasks")
        self.partial = partial
        self.result = result  # what the sweep made of the partial results, where it says
