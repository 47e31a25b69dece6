"""One execution layer: serial, a process pool and a real Dask cluster give the same bits.

The Dask tests start a real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1
(free ports), run a small safety sweep and a small layout search there, and compare with the
serial run; then one worker is killed mid-sweep and the sweep still completes, identically.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import conebot
from conebot.errors import InputError
from conebot.planning import Cell, Plan
from conebot.sweep import (
    SafetySweep,
    dask_executor,
    process_runner,
    run_tasks,
    safety_sweep,
    scenario_seeds,
)
from conebot.sweep.execution import Runner, chunks, collect
from conebot.sweep.layout import LayoutResult
from tests.helpers import run
from tests.sweep.conftest import (
    LAYOUT_BUDGET,
    LAYOUT_ORDERS,
    LAYOUT_SEED,
    SMALL_K,
    SMALL_N,
    SMALL_SEED,
)


def _square(x: int) -> int:
    return x * x


def test_seeds_are_seedsequence_spawn() -> None:
    ours = scenario_seeds(42, 5)
    ref = np.random.SeedSequence(42).spawn(5)
    for a, b in zip(ours, ref, strict=True):
        assert np.array_equal(a.generate_state(4), b.generate_state(4))
    # child i does not depend on how many were spawned: a replay needs only (seed, i)
    assert np.array_equal(scenario_seeds(42, 2)[1].generate_state(4), ref[1].generate_state(4))
    with pytest.raises(InputError, match="scenarios = 0"):
        scenario_seeds(1, 0)
    with pytest.raises(InputError, match="seed = -1"):
        scenario_seeds(-1, 3)


def test_chunks_cover_every_index_once() -> None:
    got = [i for r in chunks(11, 4) for i in r]
    assert got == list(range(11))


def test_a_process_pool_gives_the_serial_results() -> None:
    runner = process_runner(2)
    try:
        got = collect(run_tasks(_square, list(range(30)), runner), 30)
    finally:
        runner.shutdown()
    assert got == [x * x for x in range(30)]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _env() -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(conebot.__file__).parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")])
    return env


class Cluster:
    """A scheduler and worker processes on 127.0.0.1, stopped at the end."""

    def __init__(self, n_workers: int) -> None:
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        dask = [sys.executable, "-m", "dask"]
        log = subprocess.DEVNULL
        self.scheduler = subprocess.Popen(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", str(self.port), "--no-dashboard"],
            env=_env(),
            stdout=log,
            stderr=log,
        )
        self.workers = [
            subprocess.Popen(
                [
                    *dask,
                    "worker",
                    self.address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                    "--no-dashboard",
                ],
                env=_env(),
                stdout=log,
                stderr=log,
            )
            for _ in range(n_workers)
        ]

    def runner(self) -> Runner:
        """Connect once every worker has registered (a worker takes seconds to start)."""
        from distributed import Client

        deadline = time.monotonic() + 120
        while True:
            try:
                with Client(self.address, timeout=5) as c:
                    c.wait_for_workers(len(self.workers), timeout=60)
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        return dask_executor(self.address)

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    pytest.importorskip("distributed")
    c = Cluster(2)
    try:
        yield c
    finally:
        c.stop()


def test_safety_sweep_on_dask_equals_serial(
    cluster: Cluster, compact: Cell, plans: list[Plan], serial_safety: SafetySweep
) -> None:
    runner = cluster.runner()
    try:
        assert runner.workers == 2
        got = safety_sweep(compact, plans, SMALL_N, SMALL_K, SMALL_SEED, runner, chunk=1)
    finally:
        runner.shutdown()
    assert got.results == serial_safety.results  # every float, bit for bit
    assert all(r is not None for r in got.results)


def test_layout_search_from_the_command_line_on_dask_equals_serial(
    cluster: Cluster,
    serial_layout: LayoutResult,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
) -> None:
    """`conebot sweep layout --dask ADDRESS` gives the serial search's candidates; its best
    cell is a TOML file that `conebot order --cell FILE` accepts."""
    cluster.runner().shutdown()  # wait for both workers
    out = tmp_path / "lay"
    code, text, err = run(
        capsys,
        "sweep",
        "layout",
        "--cell",
        "compact",
        "--orders",
        *LAYOUT_ORDERS[0],
        "--budget",
        str(LAYOUT_BUDGET),
        "--seed",
        str(LAYOUT_SEED),
        "--dask",
        cluster.address,
        "--out",
        str(out),
        "--top",
        "100",
        "--json",
    )
    assert code == 0, err
    d = json.loads(text)
    assert d["runner"].startswith("dask") and d["evaluated"] == LAYOUT_BUDGET
    ok = serial_layout.top(100)
    assert [r["worst_cycle_s"] for r in d["top"]] == [c.worst_cycle_s for c in ok]
    for row, c in zip(d["top"], ok, strict=True):
        assert [v for k, v in row.items() if k[-2:] in ("_x", "_y", "_z")] == c.x.tolist()
    assert d["best_worst_cycle_s"] == serial_layout.best.worst_cycle_s
    assert d["shipped_worst_cycle_s"] == serial_layout.candidates[0].worst_cycle_s
    assert d["verified_worst_cycle_s"] == d["best_worst_cycle_s"]
    assert (out / "convergence.png").stat().st_size > 0 and (out / "candidates.csv").exists()
    code, text, _ = run(
        capsys, "order", *LAYOUT_ORDERS[0], "--cell", str(out / "best_cell.toml"), "--json"
    )
    assert code == 0 and json.loads(text)["feasible"] is True
    assert json.loads(text)["cycle_time_s"] == d["best_worst_cycle_s"]


def test_killing_a_worker_mid_sweep_completes_identically(
    cluster: Cluster, compact: Cell, plans: list[Plan], serial_safety: SafetySweep
) -> None:  # runs last in this module: the cluster is down to one worker afterwards
    runner = cluster.runner()
    victim = cluster.workers[0]
    done = []

    def on_done(n: int) -> None:
        done.append(n)
        if len(done) == 1:  # the first scenario is back: others are running or queued
            victim.kill()

    try:
        got = safety_sweep(
            compact, plans, SMALL_N, SMALL_K, SMALL_SEED, runner, on_done=on_done, chunk=1
        )
    finally:
        runner.shutdown()
    assert victim.poll() is not None  # it really died mid-sweep
    assert len(done) == SMALL_N
    assert got.results == serial_safety.results


def test_ctrl_c_stops_a_pool_sweep_with_the_finished_scenarios(
    compact: Cell, plans: list[Plan], serial_safety: SafetySweep
) -> None:
    """KeyboardInterrupt (what Ctrl-C raises in the main process) after the second result:
    the pool is cancelled and the finished scenarios come back, equal to the serial ones."""
    from conebot.sweep import Interrupted

    seen = []

    def on_done(n: int) -> None:
        seen.append(n)
        if len(seen) == 2:
            raise KeyboardInterrupt

    runner = process_runner(2)
    try:
        with pytest.raises(Interrupted, match="interrupted after 2 of") as info:
            safety_sweep(
                compact, plans, SMALL_N, SMALL_K, SMALL_SEED, runner, on_done=on_done, chunk=1
            )
    finally:
        runner.shutdown()
    partial = info.value.result
    assert isinstance(partial, SafetySweep)
    done = [i for i, r in enumerate(partial.results) if r is not None]
    assert len(done) == 2
    for i in done:
        assert partial.results[i] == serial_safety.results[i]


def test_ctrl_c_in_the_progress_cancels_the_queued_tasks_at_once(compact: Cell) -> None:
    """The tasks not yet started are cancelled when the interrupt is raised, not when the
    exception (which holds the iterators alive) is dropped and no runner is shut down."""
    import concurrent.futures as cf
    import time

    import conebot.sweep.safety as sweep_safety
    from conebot.planning import plan_order
    from conebot.sweep import Interrupted
    from conebot.sweep.execution import Runner

    started: list[float] = []
    original = sweep_safety.safety_chunk

    def spy(task: object) -> object:
        started.append(time.monotonic())
        return original(task)  # type: ignore[arg-type]

    def on_done(n: int) -> None:
        raise KeyboardInterrupt

    pool = cf.ThreadPoolExecutor(1)
    runner = Runner(pool, 1, "threads")
    plans = [plan_order(["mango"], compact)]
    sweep_safety.safety_chunk = spy  # type: ignore[assignment]
    try:
        with pytest.raises(Interrupted) as info:
            safety_sweep(compact, plans, 40, 0, runner=runner, on_done=on_done, chunk=4)
        at_interrupt = len(started)
        time.sleep(1.0)  # the exception is still alive here
        assert len(started) == at_interrupt <= 2 and info.value.result is not None
    finally:
        sweep_safety.safety_chunk = original  # type: ignore[assignment]
        pool.shutdown(cancel_futures=True)
