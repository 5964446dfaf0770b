"""Soak: a long exploration, watching memory and the cost per update grow.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/soak.py \\
        [--scenario box_greedy] [--sim-minutes 30] [--every 30] [--meshcat] [--record]
        [--keep-surfaces]

Runs one scenario's diagram (no travel budget) for ``--sim-minutes`` of
simulated time and, every ``--every`` simulated seconds, prints the number
of GP points n, the process's resident memory, the bytes of the GP's
buffers that hold data (its packed Cholesky factors and the cached square
ones are O(n^2); `written_nbytes`: the buffers' unwritten capacity is not
resident, so counting it hid a growth, docs/performance.md), the memory
outside them, the
wall time per simulated second of the last interval, and the wall time of
one GP update (a point added to a copy of the current model, O(n^2)).

With ``--meshcat`` the live visualizer runs too, and with ``--record`` it
also records (a recording grows with every frame by design, and keeps
every learned surface for the replay; ``--keep-surfaces`` keeps them
without recording). The last
lines compare the middle and the last report: how much memory outside the
GP grew over the second half of the run (a leak in the diagram,
visualizer or bookkeeping would show there), and the ratio of the update's
cost growth to n^2's (1.0: on its O(n^2) curve). Ratios, not seconds.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402

from drake_tactile.diagram import build_exploration_diagram  # noqa: E402
from drake_tactile.scenario import load_scenario, override_scenario  # noqa: E402


def resident_mb() -> float:
    """The process's resident set size [MB] (Linux), after glibc's
    ``malloc_trim`` has returned the free heap pages: without it the
    resident size swings by tens of MB with the allocator's fragmentation
    (measured here), which hides a steady growth."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except OSError:
        pass
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) / 1024.0
    return float("nan")


def update_seconds(gp, repeats: int = 5) -> float:
    """Median wall time of adding one surface point to ``gp``, each time on
    a private copy with room for it (made outside the timing), so the add
    is the loop's in-place O(n^2) append, not a copy-on-write clone."""
    point = gp.points[-1] + 1e-3 if gp.num_points else np.zeros(3)
    times = []
    for _ in range(repeats):
        model = gp._fork(extra_rows=1)
        start = time.perf_counter()
        model.add(point[None, :], np.array([0.0]))
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="box_greedy")
    parser.add_argument("--sim-minutes", type=float, default=30.0)
    parser.add_argument("--every", type=float, default=30.0, help="report period [s]")
    parser.add_argument("--meshcat", action="store_true")
    parser.add_argument("--record", action="store_true")
    parser.add_argument(
        "--keep-surfaces",
        action="store_true",
        help="keep every surface in Meshcat also without --record (as before "
        "2026-12-22: the growth the soak found)",
    )
    args = parser.parse_args(argv)

    duration = 60.0 * args.sim_minutes
    scenario = override_scenario(
        load_scenario(args.scenario),
        ["stop.max_travel=1e9", f"stop.max_sim_time={duration + 1.0}"],
    )
    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
    # Without a recording no replay needs the past surfaces (SurfaceVisualizer).
    diagram = build_exploration_diagram(
        scenario, meshcat, keep_surfaces=args.record or args.keep_surfaces
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    if args.record:
        meshcat.StartRecording(set_visualizations_while_recording=True)
    simulator.Initialize()
    gp_port = diagram.GetOutputPort("gp_model")

    print(
        f"soak: {args.scenario}, {args.sim_minutes:g} simulated min, meshcat "
        f"{'recording' if args.record else 'live' if meshcat else 'off'}"
    )
    print("  t[s]      n   rss[MB]  gp[MB]  other[MB]  wall/sim  update[ms]")
    rows = []
    t, last_wall = 0.0, time.perf_counter()
    while t < duration - 1e-9:
        t = min(duration, t + args.every)
        simulator.AdvanceTo(t)
        now = time.perf_counter()
        gp = gp_port.Eval(context)
        rss = resident_mb()
        # The GP's written storage: what of its buffers is resident.
        gp_mb = gp.written_nbytes / 2**20
        row = (
            t,
            gp.num_points,
            rss,
            gp_mb,
            rss - gp_mb,
            (now - last_wall) / args.every,
            1e3 * update_seconds(gp),
        )
        rows.append(row)
        print("{:6.0f} {:6d} {:9.1f} {:7.1f} {:10.1f} {:9.2f} {:11.2f}".format(*row))
        last_wall = time.perf_counter()

    if len(rows) < 3:
        print("soak: too short for a comparison; raise --sim-minutes")
        return
    mid = rows[len(rows) // 2]
    end = rows[-1]
    other_growth = end[4] - mid[4]
    per_min = other_growth / ((end[0] - mid[0]) / 60.0)
    # The cost's growth over the second half, where n is large enough for
    # the O(n^2) work to dominate the call's fixed overhead.
    n_ratio = (end[1] / mid[1]) ** 2 if mid[1] else float("nan")
    cost_ratio = end[6] / mid[6] if mid[6] else float("nan")
    print(
        f"memory outside the GP, second half: {mid[4]:.1f} -> {end[4]:.1f} MB "
        f"({per_min:+.2f} MB per simulated minute); GP data {end[3]:.1f} MB "
        f"at n = {end[1]}"
    )
    print(
        f"soak: n {mid[1]} -> {end[1]}; update cost x{cost_ratio:.2f} against "
        f"n^2 x{n_ratio:.2f} (ratio {cost_ratio / n_ratio:.2f}); other memory "
        f"{per_min:+.2f} MB/sim-min"
    )


if __name__ == "__main__":
    main()
