"""Before/after in ONE process: an older commit against this checkout (issue 12's rows).

Usage:  python benchmarks/before_after.py [--rev fef8733] [--quick] [--cpu]
        [--only ssm|fk|plan|rnea|rnea1|contacts]

(The RNEA rows need a ``--rev`` that has ``conebot.dynamics``, e.g. ``--rev d576d19``; the full
run adds them only when it does.)

The older commit's ``src/conebot`` is extracted with ``git archive`` into a temporary folder
and renamed ``conebot_base`` (its imports rewritten), so both versions run side by side, round
by round with each row's baseline library, and see the same machine load. Prints a Markdown
table: median per unit and ± half the range over the rounds (wall time, or CPU time with
``--cpu`` when the machine is shared with other jobs).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import io
import math
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
Case = tuple[Callable[[], object], int]


def base_package(rev: str) -> Path:
    """Extract ``rev``'s package as ``conebot_base`` into a temporary folder; return it."""
    out = Path(tempfile.mkdtemp(prefix="conebot_base_"))
    tar = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "src/conebot"], check=True, capture_output=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(out, filter="data")
    pkg = out / "conebot_base"
    (out / "src" / "conebot").rename(pkg)
    for f in pkg.rglob("*.py"):
        text = re.sub(r"\bconebot\.", "conebot_base.", f.read_text("utf-8"))
        text = text.replace("from conebot import", "from conebot_base import")
        f.write_text(re.sub(r"^import conebot$", "import conebot_base", text, flags=re.M))
    return out


class Bench:
    """Interleaved rounds and the Markdown rows they produce."""

    def __init__(self, rounds: int, clock: Callable[[], float]) -> None:
        self.rounds, self.clock = rounds, clock

    def run(
        self, cases: dict[str, Case], rounds: int | None = None
    ) -> dict[str, tuple[float, float]]:
        for f, _ in cases.values():
            f()  # untimed: page faults, caches, compilation
        s: dict[str, list[float]] = {k: [] for k in cases}
        for _ in range(rounds or self.rounds):
            for k, (f, units) in cases.items():
                t0 = self.clock()
                f()
                s[k].append((self.clock() - t0) / units)
        return {
            k: (statistics.median(v), (max(v) - min(v)) / statistics.median(v))
            for k, v in s.items()
        }

    @staticmethod
    def row(
        title: str, r: dict[str, tuple[float, float]], base: tuple[str, str] | None = None
    ) -> str:
        (b, sb), (a, sa) = r["before"], r["after"]
        line = f"| {title} | {fmt(b)} ±{sb / 2:.0%} | {fmt(a)} ±{sa / 2:.0%} | {b / a:.2f}× |"
        if base:
            c, sc = r[base[0]]
            line += f" {base[1]} {fmt(c)} ±{sc / 2:.0%}: before {c / b:.2f}×, after {c / a:.2f}× |"
        else:
            line += " |"
        print(line, flush=True)
        return line


def fmt(t: float) -> str:
    if t < 1e-6:
        return f"{t * 1e9:.1f} ns"
    return f"{t * 1e6:.2f} µs" if t < 1e-3 else f"{t * 1e3:.2f} ms"


def each(f: Callable[[Any], object], items: Any) -> Case:
    """A case calling f on every item (units: the items)."""

    def run() -> None:
        for it in items:
            f(it)

    return run, len(items)


def times(f: Callable[[], object], k: int) -> Case:
    """A case calling f k times (units: the calls)."""

    def run() -> None:
        for _ in range(k):
            f()

    return run, k


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--rev", default="fef8733", help="the older commit (default: fef8733)")
    ap.add_argument("--quick", action="store_true", help="fewer rounds, N = 1e5 instead of 1e6")
    ap.add_argument("--cpu", action="store_true", help="CPU time (process_time), not wall time")
    ap.add_argument(
        "--only",
        choices=("ssm", "fk", "plan", "rnea", "rnea1", "contacts"),
        help="only these rows: SSM ticks, FK, planning + verification, "
        "the RNEA torques, inverse dynamics of one state or the contact "
        "check",
    )
    args = ap.parse_args()
    sys.path[:0] = [str(base_package(args.rev)), str(ROOT / "src"), str(ROOT)]
    import conebot_base
    from ruckig import InputParameter, Ruckig, Trajectory

    import conebot
    from tests.oracles import rtb_robot

    new = {
        m: importlib.import_module(f"conebot.{m}")
        for m in ("config", "safety.ssm", "model.distance", "model.shapes", "trajectory")
    }
    old = {m: importlib.import_module(f"conebot_base.{m}") for m in new}
    bench = Bench(3 if args.quick else 7, time.process_time if args.cpu else time.perf_counter)
    rows = [
        "| row | before | after | speed-up | baseline in the same rounds |",
        "|---|---|---|---|---|",
    ]
    print("\n".join(rows))
    if args.only == "ssm":
        ssm_rows(bench, rows, new, old, args.quick)
        return 0
    if args.only == "plan":
        plan_rows(bench, rows, args.quick)
        return 0
    if args.only == "rnea":
        rnea_rows(bench, rows, args.rev)
        return 0
    if args.only == "rnea1":
        cfg = [importlib.import_module(f"{m}.config") for m in ("conebot", "conebot_base")]
        one_state_rows(
            bench,
            rows,
            cfg[0].load_cell("default").arm,
            cfg[1].load_cell("default").arm,
            importlib.import_module("conebot_base.dynamics.rnea"),
        )
        return 0
    if args.only == "contacts":
        contact_rows(bench, rows, new, old, args.quick)
        return 0
    arm, armb = conebot.seed_arm(), conebot_base.seed_arm()
    if args.only == "fk":
        fk_rows(bench, rows, arm, armb, conebot, conebot_base)
        return 0
    rng = np.random.default_rng(1)
    qt = conebot.level_configuration(arm, rng.uniform(-math.pi, math.pi, (300, 3)))
    T = conebot.fk(arm, conebot.wrap_angle(qt))
    P, home = T[:, :3, 3].copy(), np.zeros(4)
    ets = rtb_robot(arm).ets()

    def rtb(Tk: np.ndarray) -> object:
        return ets.ik_LM(Tk, q0=home, ilimit=100, slimit=10, tol=1e-24, k=1e-8, method="sugihara")

    P10 = np.tile(P, (10, 1))  # closed form: 3,000 calls a round, not one short burst
    q_ref = rng.uniform(-math.pi, math.pi, 4)
    for title, fo, fn, targets in (
        (
            "IK closed form per call (4 branches)",
            lambda p: conebot_base.ik(armb, p),
            lambda p: conebot.ik(arm, p),
            P10,
        ),
        (
            "IK closed form per call (4 branches, sorted by q_ref)",
            lambda p: conebot_base.ik(armb, p, q_ref=q_ref),
            lambda p: conebot.ik(arm, p, q_ref=q_ref),
            P10,
        ),
        (
            "IK LM per call",
            lambda p: conebot_base.ik_numeric(armb, p, home),
            lambda p: conebot.ik_numeric(arm, p, home),
            P,
        ),
    ):
        r = bench.run(
            {"before": each(fo, targets), "after": each(fn, targets), "rtb": each(rtb, T)}
        )
        rows.append(bench.row(title, r, ("rtb", "rtb ik_LM")))
    N = 100_000 if args.quick else 1_000_000
    qb = conebot.level_configuration(arm, rng.uniform(-math.pi, math.pi, (N, 3)))
    PB = conebot.tcp_position(arm, qb)
    for title, fo, fn, n in (
        (
            f"IK closed form batched N={N:.0e}, verify=False, per target",
            lambda: conebot_base.ik_batch(armb, PB, verify=False),
            lambda: conebot.ik_batch(arm, PB, verify=False),
            N,
        ),
        (
            "IK closed form batched N=2e5, verify=True, per target",
            lambda: conebot_base.ik_batch(armb, PB[:200_000]),
            lambda: conebot.ik_batch(arm, PB[:200_000]),
            200_000,
        ),
        (
            "IK LM batched N=1e4, per target",
            lambda: conebot_base.ik_numeric_batch(armb, PB[:10_000], home),
            lambda: conebot.ik_numeric_batch(arm, PB[:10_000], home),
            10_000,
        ),
    ):
        rows.append(bench.row(title, bench.run({"before": (fo, n), "after": (fn, n)})))
    fk_rows(bench, rows, arm, armb, conebot, conebot_base)
    inp, traj, otg = InputParameter(1), Trajectory(1), Ruckig(1)
    inp.current_position, inp.target_position = [0.0], [math.pi / 2]
    a20 = math.radians(20)

    def ruckig_calc() -> None:
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [0.5], [a20], [1.0]
        otg.calculate(inp, traj)

    r = bench.run(
        {
            "before": times(
                lambda: old["trajectory"].jerk_limited(math.pi / 2, 0.5, a20, 1.0), 1000
            ),
            "after": times(
                lambda: new["trajectory"].jerk_limited(math.pi / 2, 0.5, a20, 1.0), 1000
            ),
            "ruckig": times(ruckig_calc, 1000),
        },
        5 if args.quick else 21,
    )
    rows.append(bench.row("jerk-limited profile per call", r, ("ruckig", "ruckig calculate")))
    cell, cellb = new["config"].load_cell("default"), old["config"].load_cell("default")
    M = 10_000 if args.quick else 100_000
    S, _ = new["model.shapes"].link_capsules(cell.arm, rng.uniform(-math.pi, math.pi, (M, 4)))
    C, rl = rng.uniform(-2, 2, (M, 3)), np.array(cell.geometry.link_radius)
    ends = (S[:, :, 0], S[:, :, 1], rl, C[:, None, :], 0.2)
    r = bench.run(
        {
            "before": (lambda: old["model.distance"].capsule_sphere_distance(*ends), M),
            "after": (lambda: new["model.distance"].capsule_sphere_distance(*ends), M),
        }
    )
    rows.append(bench.row(f"capsule–sphere batched, {M:.0e} steps × 4 links, per step", r))
    qd = np.array([0.3, -0.2, 0.4, 0.1])
    for k in (10, 50):
        cen, rad = rng.uniform(-2, 2, (k, 3)), np.full(k, 0.2)
        r = bench.run(
            {
                "before": times(
                    lambda c=cen, s=rad: old["safety.ssm"].separations(cellb, qd, c, s), 300
                ),
                "after": times(
                    lambda c=cen, s=rad: new["safety.ssm"].separations(cell, qd, c, s), 300
                ),
            },
            5 if args.quick else 15,
        )
        rows.append(bench.row(f"SSM separations(), {k} people", r))
    ssm_rows(bench, rows, new, old, args.quick)
    if importlib.util.find_spec("conebot_base.dynamics") is not None:
        rnea_rows(bench, rows, args.rev)
    plan_rows(bench, rows, args.quick)
    contact_rows(bench, rows, new, old, args.quick)
    return 0


def plan_rows(bench: Bench, rows: list[str], quick: bool) -> None:
    """plan_order (planned and verified) and verify_plan alone on the shipped cells, and a
    ``conebot serve`` of every order of the default cell (each cycle from the last's home)."""
    pn = importlib.import_module("conebot.planning")
    po = importlib.import_module("conebot_base.planning")
    cn, co = (importlib.import_module(f"{m}.config") for m in ("conebot", "conebot_base"))
    order = ("vanilla", "chocolate", "mango")
    for cname, k in (("default", 20), ("compact", 5), ("counter", 1)):
        cell, cellb = cn.load_cell(cname), co.load_cell(cname)
        r = bench.run(
            {
                "before": times(lambda c=cellb: po.plan_order(order, c), k),
                "after": times(lambda c=cell: pn.plan_order(order, c), k),
            },
            3 if quick or cname == "counter" else None,
        )
        rows.append(bench.row(f"plan_order + verify, {cname}, 3 flavors, per plan", r))
        if cname == "default":
            plan, planb = pn.plan_order(order, cell), po.plan_order(order, cellb)
            r = bench.run(
                {
                    "before": times(lambda a=(planb, cellb): po.verify_plan(*a), k),
                    "after": times(lambda a=(plan, cell): pn.verify_plan(*a), k),
                }
            )
            rows.append(bench.row(f"verify_plan alone, {cname}, 3 flavors, per plan", r))

    def serve(mod: Any, cell: Any) -> Case:
        orders = mod.all_orders(cell)

        def run() -> None:
            q = cell.station("home").q
            for o in orders:
                q = mod.plan_order(o, cell, home_q=q).arrivals[-1][1]

        return run, len(orders)

    cell, cellb = cn.load_cell("default"), co.load_cell("default")
    r = bench.run({"before": serve(po, cellb), "after": serve(pn, cell)}, 3 if quick else None)
    rows.append(
        bench.row(
            f"serve every order of the default cell (39), per order; orders/s: "
            f"{1 / r['before'][0]:.0f} → {1 / r['after'][0]:.0f}",
            r,
        )
    )


def rnea_rows(bench: Bench, rows: list[str], rev: str) -> None:
    """torque_terms on a 3-flavor default plan's torque-check samples, and at 1e4 and 1e5."""
    if importlib.util.find_spec("conebot_base.dynamics") is None:
        raise SystemExit(f"--rev {rev} has no conebot.dynamics; name a later one (d576d19)")
    from conebot.config import load_cell
    from conebot.dynamics import feasibility, torque_terms
    from conebot.planning import plan_order

    old = importlib.import_module("conebot_base.dynamics.rnea")
    cell = load_cell("default")
    arm, armb = cell.arm, importlib.import_module("conebot_base.config").load_cell("default").arm
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    assert cell.arm.dynamics is not None
    samples = getattr(feasibility, "_samples", None)  # the torque check's own instants
    if samples is not None:
        t, q, qd, qdd = samples(plan, 1e-3)
    else:  # as many instants, evenly spaced, should _samples change its name
        t = np.linspace(0.0, plan.cycle_time_s, 792)
        q, qd, qdd = plan.evaluate(t)[:3]
    m = feasibility.payload_schedule(plan, cell.arm.dynamics.payload, t)
    rng = np.random.default_rng(4)
    for title, args, calls in (
        (f"torque_terms, default 3-flavor plan's {len(t)} samples, per call", (q, qd, qdd, m), 20),
        *(
            (
                f"torque_terms, {n:.0e} random states, per call",
                (*rng.uniform(-2, 2, (3, n, 4)), rng.uniform(0, 1, n)),
                1,
            )
            for n in (10_000, 100_000)
        ),
    ):
        r = bench.run(
            {
                "before": times(lambda a=args: old.torque_terms(armb, *a), calls),
                "after": times(lambda a=args: torque_terms(arm, *a), calls),
            }
        )
        rows.append(bench.row(title, r))
    one_state_rows(bench, rows, arm, armb, old)


def one_state_rows(bench: Bench, rows: list[str], arm: Any, armb: Any, old: Any) -> None:
    """inverse_dynamics of one state (4,) per call (issue 25), pinocchio's rnea beside it (on
    the exported URDF with conebot's gravity, 9.80665, and the rotors' armature; without the
    joint friction conebot adds)."""
    import pinocchio as pin

    from conebot.dynamics import inverse_dynamics
    from tests.oracles import pin_from_urdf

    rng = np.random.default_rng(5)
    states = [tuple(x) for x in rng.uniform(-2, 2, (300, 3, 4))]
    model = pin_from_urdf(arm, 0.4)
    data = model.createData()
    r = bench.run(
        {
            "before": each(lambda x: old.inverse_dynamics(armb, *x, 0.4), states),
            "after": each(lambda x: inverse_dynamics(arm, *x, 0.4), states),
            "pin": each(lambda x: pin.rnea(model, data, *x), states),
        },
        max(bench.rounds, 7),
    )
    rows.append(
        bench.row("inverse_dynamics, one state (4,), per call", r, ("pin", "pinocchio rnea"))
    )


def fk_rows(bench: Bench, rows: list[str], arm: Any, armb: Any, new: Any, old: Any) -> None:
    """Batched FK at N = 1e6 (the issue's size, also with --quick), one configuration, peak."""
    import tracemalloc

    import pinocchio as pin

    from tests.oracles import pin_model

    N = 1_000_000
    rng = np.random.default_rng(2)
    Q = rng.uniform(-math.pi, math.pi, (N, 4))
    model = pin_model(arm)
    data = model.createData()
    fid = model.getFrameId("tcp")

    def pin_fk(q: np.ndarray) -> None:
        pin.framesForwardKinematics(model, data, q)
        data.oMf[fid].homogeneous  # noqa: B018

    r = bench.run(
        {
            "before": (lambda: old.fk(armb, Q), N),
            "after": (lambda: new.fk(arm, Q), N),
            "pin": each(pin_fk, Q[:2000]),
        },
        max(bench.rounds, 7),
    )
    rows.append(bench.row(f"FK batched N={N:.0e}, per config", r, ("pin", "pinocchio loop")))
    chunk, k = 8192, N // 8192
    src, dst = rng.uniform(-1, 1, (14, chunk)), np.empty((14, chunk))  # a kernel's working set

    def passes() -> None:  # the 46 arithmetic passes of FK (planar.sincos, tail_sums, entries)
        for _ in range(k):
            for i in range(46):
                np.multiply(src[i % 14], src[(i + 5) % 14], out=dst[(i + 3) % 14])

    def tans() -> None:  # its 4 tangents
        for _ in range(k):
            np.tan(src[:4], out=dst[:4])

    r = bench.run(
        {
            "write": (lambda: np.empty((N, 16)).fill(1.0), N),
            "passes": (passes, N),
            "tan": (tans, N),
        },
        max(bench.rounds, 7),
    )
    line = (
        f"| FK floor in numpy, per config: fresh (N, 4, 4) write {fmt(r['write'][0])} "
        f"±{r['write'][1] / 2:.0%} + 46 passes {fmt(r['passes'][0])} ±{r['passes'][1] / 2:.0%}"
        f" + 4 tan {fmt(r['tan'][0])} ±{r['tan'][1] / 2:.0%} | | | | |"
    )
    print(line, flush=True)
    rows.append(line)
    q1 = list(Q[:3000])
    r = bench.run(
        {
            "before": each(lambda q: old.fk(armb, q), q1),
            "after": each(lambda q: new.fk(arm, q), q1),
            "pin": each(pin_fk, q1),
        },
        max(bench.rounds, 7),
    )
    rows.append(bench.row("FK per call, one configuration (4,)", r, ("pin", "pinocchio")))
    peaks = []
    for f, a in ((old.fk, armb), (new.fk, arm)):
        tracemalloc.start()
        f(a, Q)
        peaks.append(tracemalloc.get_traced_memory()[1] / N)
        tracemalloc.stop()
    line = f"| FK batched N={N:.0e}, memory peak per config | {peaks[0]:.1f} B | {peaks[1]:.1f} B"
    line += f" | {peaks[0] / peaks[1]:.2f}× | output alone: 128 B |"
    print(line, flush=True)
    rows.append(line)


def ssm_rows(
    bench: Bench, rows: list[str], new: dict[str, Any], old: dict[str, Any], quick: bool
) -> None:
    """One live SSM tick with 10 and 50 people, and whole monitored cycles with 4 walkers."""
    import conebot.planning as planning_new

    planning_old = importlib.import_module(old["config"].__name__.replace("config", "planning"))
    obst_new = importlib.import_module("conebot.safety.obstacles")
    obst_old = importlib.import_module(old["safety.ssm"].__name__.replace("ssm", "obstacles"))
    rng = np.random.default_rng(3)
    for cname, order in (("compact", ["vanilla"]), ("default", ["vanilla", "chocolate", "mango"])):
        cell, cellb = new["config"].load_cell(cname), old["config"].load_cell(cname)
        plan, planb = planning_new.plan_order(order, cell), planning_old.plan_order(order, cellb)
        ends = [(f"p{i}", [-3.0, 2 - i, 0.8], [3.0, 2 - i, 0.8], 0.25, 0, 30) for i in range(4)]
        ppl = [obst_new.constant_velocity(*e) for e in ends]
        pplb = [obst_old.constant_velocity(*e) for e in ends]
        ticks = len(new["safety.ssm"].monitor_plan(plan, cell, ppl).t)
        r = bench.run(
            {
                "before": (lambda a=(planb, cellb, pplb): old["safety.ssm"].monitor_plan(*a), 1),
                "after": (lambda a=(plan, cell, ppl): new["safety.ssm"].monitor_plan(*a), 1),
            },
            3 if quick else 7,
        )
        rows.append(
            bench.row(
                f"SSM monitor_plan, {cname} {' '.join(order)}, 4 walkers "
                f"({ticks} ticks), per cycle",
                r,
            )
        )
        if cname != "compact" or not hasattr(old["safety.ssm"], "SsmMonitor"):
            continue
        for k in (10, 50):
            cen, rad = rng.uniform(-2, 2, (k, 3)), np.full(k, 0.2)
            spd, names = [1.0] * k, [f"p{i}" for i in range(k)]

            def live(mod: Any, pl: Any, ce: Any, people: tuple[Any, ...]) -> Case:
                fresh = [mod.SsmMonitor(pl, ce) for _ in range(20)]  # built outside the clock

                def run() -> None:  # a monitor's ticks over the first 1.5 s of the cycle
                    mon, t = fresh.pop(), 0.0
                    for _ in range(300):
                        mon.step(t, *people)
                        t += 0.005

                return run, 300

            group = (cen, rad, spd, names)
            r = bench.run(
                {
                    "before": live(old["safety.ssm"], planb, cellb, group),
                    "after": live(new["safety.ssm"], plan, cell, group),
                },
                5 if quick else 15,
            )
            rows.append(bench.row(f"SSM live tick SsmMonitor.step, compact, {k} people", r))


def contact_rows(
    bench: Bench, rows: list[str], new: dict[str, Any], old: dict[str, Any], quick: bool
) -> None:
    """The continuous contact check of a 3-flavor plan (as the verifier calls it: the cell's
    clearance, no people) on the shipped cells, with 4 walkers on the default cell, and the
    planning that calls it on candidate legs (detours) on the compact and counter cells."""
    import conebot.planning as planning_new

    planning_old = importlib.import_module(old["config"].__name__.replace("config", "planning"))
    ct_new = importlib.import_module("conebot.collision.contacts")
    cl_new = importlib.import_module("conebot.collision.clearance")
    base = planning_old.__name__.rsplit(".", 1)[0]
    try:  # the check's room since issue 26 item 2; planning/ before
        ct_old = importlib.import_module(base + ".collision.contacts")
        cl_old = importlib.import_module(base + ".collision.clearance")
    except ModuleNotFoundError:
        ct_old = cl_old = importlib.import_module(planning_old.__name__ + ".contacts")
    obst_new = importlib.import_module("conebot.safety.obstacles")
    obst_old = importlib.import_module(old["safety.ssm"].__name__.replace("ssm", "obstacles"))
    order = ["vanilla", "chocolate", "mango"]
    for cname in ("default", "compact", "counter"):
        cell, cellb = new["config"].load_cell(cname), old["config"].load_cell(cname)
        plan, planb = planning_new.plan_order(order, cell), planning_old.plan_order(order, cellb)
        cl, clb = cl_new.Clearance(cell.clearance_m), cl_old.Clearance(cellb.clearance_m)
        r = bench.run(
            {
                "before": times(lambda a=(planb, cellb, (), clb): ct_old.check_collisions(*a), 10),
                "after": times(lambda a=(plan, cell, (), cl): ct_new.check_collisions(*a), 10),
            },
            5 if quick else 15,
        )
        rows.append(bench.row(f"check_collisions, {cname} 3 flavors, cell clearance", r))
        if cname == "default":
            ends = [(f"p{i}", [-3.0, 2 - i, 0.8], [3.0, 2 - i, 0.8], 0.25, 0, 30) for i in range(4)]
            ppl = [obst_new.constant_velocity(*e) for e in ends]
            pplb = [obst_old.constant_velocity(*e) for e in ends]
            r = bench.run(
                {
                    "before": times(lambda a=(planb, cellb, pplb): ct_old.check_collisions(*a), 3),
                    "after": times(lambda a=(plan, cell, ppl): ct_new.check_collisions(*a), 3),
                },
                3 if quick else 7,
            )
            rows.append(bench.row("check_collisions, default 3 flavors, 4 walkers", r))
        else:
            r = bench.run(
                {
                    "before": (lambda c=cellb: planning_old.plan_order(order, c), 1),
                    "after": (lambda c=cell: planning_new.plan_order(order, c), 1),
                },
                3 if quick else 5,
            )
            rows.append(bench.row(f"plan_order, {cname} 3 flavors (checks candidate legs)", r))


if __name__ == "__main__":
    raise SystemExit(main())
