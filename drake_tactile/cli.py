"""drake-tactile: active tactile shape exploration with query paths on Drake.

Commands:
  drake-tactile explore --scenario NAME|FILE --out DIR [overrides]
      Run one exploration; writes run.json, surface.obj, data.npz, plots and
      (with Meshcat) meshcat.html to DIR, and prints the Meshcat URL.
  drake-tactile demo [--out DIR]
      The flagship demo with Meshcat.
  drake-tactile compare --object SHAPE --out DIR
      Random and active point probing against the sliding strategies
      (the paper's Fig. 3e/f).
  drake-tactile sweep SPEC.yaml --out DIR [--workers N] [--ray-address ADDR]
      Many explorations (objects x placements x sizes x seeds x strategies x
      overrides) on local processes or Ray; resumable; writes DIR/summary.csv,
      DIR/summary.md and figures. `sweep --report DIR` rebuilds the report;
      `sweep --compare BEFORE AFTER` prints two sweeps side by side.
  drake-tactile diagram --scenario NAME|FILE --out diagram.svg
      The system diagram (Drake's Graphviz output, rates in the labels);
      writes the .dot file too, and the .svg/.png when Graphviz's `dot` is
      installed.
  drake-tactile show DIR
      Serve a finished run: its learned surface beside the true object in
      Meshcat, and its meshcat.html recording to replay.
  drake-tactile animate DIR [--out FILE.gif] [--frames N]
      An animated GIF of a finished run's learned surface growing
      (default DIR/growth.gif, 12 frames).
  drake-tactile scenarios
      List the shipped scenarios.

Errors print one line; set DRAKE_TACTILE_DEBUG=1 for the traceback.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from drake_tactile import __version__

DEMO_SCENARIO = "pr2_bowl_greedy"
_SHAPES = ("box", "sphere", "cylinder", "ellipsoid", "salad_bowl")


def _apply_overrides(scenario, args):
    from drake_tactile.scenario import (
        ObjectConfig,
        override_scenario,
        validate_scenario,
    )

    if args.set:
        scenario = override_scenario(scenario, args.set)
    if args.strategy is not None:
        scenario.strategy.kind = args.strategy
    if args.seed is not None:
        scenario.seed = args.seed
    if args.max_travel is not None:
        scenario.stop.max_travel = args.max_travel
    if args.sim_time is not None:
        scenario.stop.max_sim_time = args.sim_time
    if args.object is not None:
        # The new object takes the scenario's placement (position and yaw).
        placement = {
            "position": list(scenario.object.position),
            "yaw": scenario.object.yaw,
        }
        if args.object in _SHAPES:
            scenario.object = ObjectConfig(shape=args.object, **placement)
        elif Path(args.object).suffix.lower() in (".obj", ".stl"):
            path = Path(args.object).resolve()
            if not path.exists():
                raise FileNotFoundError(f"mesh file not found: {args.object}")
            scenario.object = ObjectConfig(shape="mesh", path=str(path), **placement)
        else:
            raise ValueError(
                f"unknown object '{args.object}'; use one of {', '.join(_SHAPES)} "
                "or a path to a .obj/.stl file"
            )
    validate_scenario(scenario)
    return scenario


def start_meshcat(host: str = "localhost"):
    """Drake's Meshcat server on ``host`` (only this machine by default;
    Drake's own default listens on every interface)."""
    from pydrake.geometry import Meshcat, MeshcatParams

    meshcat = Meshcat(MeshcatParams(host=host))
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def _explore(args) -> int:
    from drake_tactile.run import load_resume, run
    from drake_tactile.scenario import load_scenario

    resume = None
    if getattr(args, "resume", None):
        if args.scenario is not None:
            raise ValueError("--resume DIR takes the scenario from DIR; no --scenario")
        scenario, resume = load_resume(args.resume)
        scenario = _apply_overrides(scenario, args)
        out = Path(args.resume)
    elif args.scenario is None:
        raise ValueError("explore needs --scenario NAME|FILE (or --resume DIR)")
    else:
        scenario = _apply_overrides(load_scenario(args.scenario), args)
        out = Path(args.out)
    meshcat = None if args.no_meshcat else start_meshcat(args.meshcat_host)
    print(
        f"Exploring '{scenario.name}' ({scenario.strategy.kind}, "
        f"{scenario.object.shape}); results go to {out.resolve()}",
        flush=True,
    )
    if resume is not None:
        print(
            f"Resuming at {resume.travel_m:.2f} m of travel, "
            f"t = {resume.time_s:.1f} s, {len(resume.points)} tactile points"
            + ("" if resume.robot_state is not None else " (robot from its start)"),
            flush=True,
        )
    record = run(scenario, out, meshcat=meshcat, progress=not args.quiet, resume=resume)
    s = record["summary"]

    def fmt(value, spec, unit="", scale=1.0):
        return format(scale * value, spec) + unit if value is not None else "n/a"

    print(
        f"Done ({s['stop_reason']}): travel {s['travel_m']:.2f} m, "
        f"{s['n_points']} points, U {fmt(s['final_uncertainty'], '.4f')}, "
        f"Hausdorff {fmt(s['final_hausdorff_m'], '.3f', ' m')}, "
        f"coverage {fmt(s.get('coverage'), '.0f', ' %', 100.0)}, "
        f"F-score at 2 cm {fmt(s.get('fscore_2cm'), '.2f')}, "
        f"contact {fmt(s['contact_fraction'], '.0f', ' %', 100.0)}, "
        f"max force {fmt(s['max_contact_force_n'], '.2f', ' N')}, "
        f"real-time factor {fmt(s['realtime_factor'], '.2f')}"
    )
    print(f"Wrote {out.resolve()}/run.json, surface.obj, data.npz and plots")
    if meshcat is not None and (args.wait or args.command == "demo"):
        if sys.stdin.isatty():
            meshcat.PublishRecording()
            input(
                f"Meshcat at {meshcat.web_url()} replays the run (Animations "
                "panel); press Enter to quit. "
            )
    return 0


def _compare(args) -> int:
    from drake_tactile.compare import compare

    runs = None
    if args.runs:
        bad = [r for r in args.runs if "=" not in r]
        if bad:
            raise ValueError(f"--runs takes NAME=DIR pairs, got '{bad[0]}'")
        runs = dict(r.split("=", 1) for r in args.runs)
    compare(
        args.object,
        Path(args.out),
        seed=args.seed or 0,
        n_probes=args.probes,
        max_travel=args.max_travel,
        sliding_runs=runs,
    )
    return 0


def _sweep(args) -> int:
    from drake_tactile.sweep import report, run_sweep

    if args.compare is not None:
        if args.spec is not None or args.report is not None:
            raise ValueError("--compare BEFORE AFTER takes no spec and no --report")
        from drake_tactile.sweep import compare_sweeps

        print(compare_sweeps(*args.compare), end="")
        return 0
    if args.report is not None:
        if args.spec is not None:
            raise ValueError("give either a sweep spec or --report DIR, not both")
        report(args.report, progress=not args.quiet)
        return 0
    if args.spec is None or args.out is None:
        raise ValueError("sweep needs a spec and --out DIR (or --report DIR)")
    summary = run_sweep(
        args.spec,
        args.out,
        workers=args.workers,
        ray_address=args.ray_address,
        extra_set=args.set,
        progress=not args.quiet,
    )
    return 0 if summary["n_failed"] == 0 else 1


def _diagram(args) -> int:
    import shutil
    import subprocess

    from drake_tactile.diagram import build_exploration_diagram, graphviz_with_rates
    from drake_tactile.scenario import load_scenario

    out = Path(args.out)
    fmt = out.suffix.lstrip(".").lower() or "svg"
    if fmt not in ("svg", "png", "pdf", "dot"):
        raise ValueError(f"--out must end in .svg, .png, .pdf or .dot, got {out}")
    if args.scenario is None:
        raise ValueError("diagram needs --scenario NAME|FILE")
    scenario = _apply_overrides(load_scenario(args.scenario), args)
    diagram = build_exploration_diagram(scenario)
    dot_path = out.with_suffix(".dot")
    out.parent.mkdir(parents=True, exist_ok=True)
    dot_path.write_text(graphviz_with_rates(diagram, scenario, args.depth))
    if fmt == "dot":
        print(f"Wrote {dot_path}")
        return 0
    dot = shutil.which("dot")
    if dot is None:
        print(
            f"Wrote {dot_path}; Graphviz's `dot` is not installed (Debian: apt "
            f"install graphviz), render it with: dot -T{fmt} {dot_path} -o {out}"
        )
        return 0
    subprocess.run([dot, f"-T{fmt}", str(dot_path), "-o", str(out)], check=True)
    print(f"Wrote {out} and {dot_path}")
    return 0


def _show(args) -> int:
    from drake_tactile.show import show

    meshcat, url, server = show(args.run_dir, host=args.meshcat_host)
    print(
        f"Meshcat: {meshcat.web_url()} (learned surface, true object beside it)",
        flush=True,
    )
    if url is not None:
        print(f"Recording: {url} (replay in the Animations panel)", flush=True)
    if sys.stdin.isatty():
        input("Press Enter to quit. ")
    if server is not None:
        server.shutdown()
    return 0


def _animate(args) -> int:
    from drake_tactile.animate import animate_run

    # --frames is parsed here, not by argparse (whose error is two lines).
    try:
        frames = int(args.frames)
    except ValueError:
        raise ValueError(
            f"--frames takes a whole number, got '{args.frames}'"
        ) from None
    if frames < 1:
        raise ValueError(f"--frames must be at least 1, got {frames}")
    run_dir = Path(args.run_dir)
    out = Path(args.out) if args.out is not None else run_dir / "growth.gif"
    animation = animate_run(run_dir, out, frames=frames)
    print(
        f"Wrote {out} ({len(animation.n_points)} frames, "
        f"{animation.n_points[0]} to {animation.n_points[-1]} points)"
    )
    return 0


def _scenarios(args) -> int:
    from drake_tactile.scenario import scenario_names

    for name in scenario_names():
        print(name)
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-tactile",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--version", action="version", version=f"drake-tactile {__version__}"
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def add_run_flags(p, default_scenario=None):
        p.add_argument(
            "--scenario",
            default=default_scenario,
            help="shipped scenario name, YAML file, or YAML string",
        )
        p.add_argument(
            "--out",
            default="out/" + (default_scenario or "run"),
            help="output directory",
        )
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a scenario field, e.g. controller.compliance=0.8 "
            "(dotted key, YAML value; repeatable; applied before the flags below)",
        )
        p.add_argument(
            "--strategy",
            choices=[
                "greedy",
                "global",
                "frontier",
                "random_probing",
                "active_probing",
            ],
        )
        p.add_argument("--object", help=f"{', '.join(_SHAPES)} or a .obj/.stl path")
        p.add_argument("--seed", type=int)
        p.add_argument("--max-travel", type=float, help="travel budget [m]")
        p.add_argument("--sim-time", type=float, help="simulated-time budget [s]")
        p.add_argument("--no-meshcat", action="store_true", help="no visualization")
        p.add_argument(
            "--meshcat-host",
            default="localhost",
            metavar="HOST",
            help="address Meshcat listens on (default localhost; '*' for every "
            "interface)",
        )
        p.add_argument(
            "--wait",
            action="store_true",
            help="keep Meshcat serving after the run until Enter",
        )
        p.add_argument("--quiet", action="store_true", help="no progress bar")

    explore = sub.add_parser("explore", help="run one exploration scenario")
    add_run_flags(explore)
    explore.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the interrupted run in DIR (its scenario; flags such as "
        "--max-travel still apply)",
    )
    explore.set_defaults(func=_explore)

    demo = sub.add_parser("demo", help="the flagship demo, with Meshcat")
    add_run_flags(demo, DEMO_SCENARIO)
    demo.set_defaults(func=_explore)

    compare = sub.add_parser("compare", help="point probing vs sliding (Fig. 3e/f)")
    compare.add_argument("--object", default="box", choices=list(_SHAPES))
    compare.add_argument("--out", default="out/compare")
    compare.add_argument("--seed", type=int, default=0)
    compare.add_argument("--probes", type=int, default=60)
    compare.add_argument(
        "--max-travel", type=float, help="travel budget of the sliding runs [m]"
    )
    compare.add_argument(
        "--runs",
        nargs="+",
        metavar="NAME=DIR",
        help="reuse existing sliding runs (e.g. greedy=out/box_greedy)",
    )
    compare.set_defaults(func=_compare)

    sweep = sub.add_parser("sweep", help="many explorations, in parallel or on Ray")
    sweep.add_argument("spec", nargs="?", help="sweep spec YAML (or a name in sweeps/)")
    sweep.add_argument("--out", help="sweep directory (created; resumable)")
    sweep.add_argument(
        "--workers", type=int, help="parallel cases (default: the number of cores)"
    )
    sweep.add_argument(
        "--ray-address",
        metavar="ADDR",
        help="run the cases on a Ray cluster; 'local' starts one here",
    )
    sweep.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field of every case's scenario (repeatable)",
    )
    sweep.add_argument(
        "--report", metavar="DIR", help="only rebuild the report of a sweep in DIR"
    )
    sweep.add_argument(
        "--compare",
        nargs=2,
        metavar=("BEFORE", "AFTER"),
        help="print two sweeps of the same cases side by side (Markdown)",
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress output")
    sweep.set_defaults(func=_sweep)

    diagram = sub.add_parser("diagram", help="draw the system diagram (Graphviz)")
    add_run_flags(diagram)
    diagram.set_defaults(out="diagram.svg", func=_diagram)
    diagram.add_argument(
        "--depth", type=int, default=1, help="how many levels of subsystems to draw"
    )

    show = sub.add_parser("show", help="serve a finished run in Meshcat")
    show.add_argument("run_dir", metavar="DIR", help="the run's --out folder")
    show.add_argument("--meshcat-host", default="localhost", metavar="HOST")
    show.set_defaults(func=_show)

    animate = sub.add_parser(
        "animate", help="a GIF of a finished run's learned surface growing"
    )
    animate.add_argument("run_dir", metavar="DIR", help="the run's --out folder")
    animate.add_argument(
        "--out", metavar="FILE.gif", help="the GIF to write (default DIR/growth.gif)"
    )
    animate.add_argument(
        "--frames",
        default="12",
        metavar="N",
        help="how many frames, spread over the run, the last of all its data "
        "(default 12)",
    )
    animate.set_defaults(func=_animate)

    scenarios = sub.add_parser("scenarios", help="list the shipped scenarios")
    scenarios.set_defaults(func=_scenarios)
    return parser


def _raise_on_sigterm(signum, frame):
    # A run catches this like Ctrl-C and writes what it has learned; should
    # the exception be lost, the run raises it at its next tick.
    from drake_tactile.run import request_stop

    request_stop("SIGTERM")
    raise KeyboardInterrupt("SIGTERM")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_on_sigterm)
    try:
        return args.func(args)
    except KeyboardInterrupt as e:
        terminated = str(e) == "SIGTERM"
        print(
            f"drake-tactile: {'terminated' if terminated else 'interrupted'} "
            "(a run writes what it learned so far; a sweep keeps its finished "
            "cases)",
            file=sys.stderr,
        )
        return 143 if terminated else 130
    except (ValueError, OSError, RuntimeError) as e:
        if os.environ.get("DRAKE_TACTILE_DEBUG"):
            raise
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"drake-tactile: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
