"""The `wheelleg` command line: run, list, plot, model export, export, replay, view,
teleop, campaign."""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace
from datetime import datetime
from pathlib import Path
from typing import NoReturn

# One BLAS thread: the 1 kHz loop's small matrices only lose to threading overhead.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


class BadInput(Exception):
    """A user error: reported as one line, exit status 2."""


def _load(name: str):
    from wheelleg.scenarios import ScenarioError, load_scenario

    try:
        return load_scenario(name)
    except ScenarioError as e:
        raise BadInput(str(e)) from None


def preflight(scenario) -> None:
    """Refuse, before any run folder exists, a scenario whose start cannot be set up or
    whose expectations name a metric its run will not report or whose path the robot
    cannot follow."""
    from wheelleg.control.posture import balanced_stance, initial_posture
    from wheelleg.eval.catalogue import check_expectations
    from wheelleg.models.reachability import Unreachable
    from wheelleg.planning.crawl_path import PathRefused, check_crawl_path
    from wheelleg.robot.dynamics import Dynamics
    from wheelleg.scenarios import ScenarioError

    try:
        check_expectations(scenario)
    except ScenarioError as e:
        raise BadInput(str(e)) from None
    init = scenario.robot.initial
    where = scenario.source or scenario.name
    dyn = Dynamics()
    try:
        initial_posture(init.pose, dyn, init.com_height_m, init.torso_height_m)
    except Unreachable as e:
        key = "torso_height_m" if init.pose == "crawl" else "com_height_m"
        raise BadInput(f"{where}: robot.initial.{key}: {e}") from None
    balance = scenario.controllers.balance
    for key in ("h_min_m", "h_max_m", "stance_max_m"):
        h = getattr(balance, key)
        if h is not None:
            try:
                balanced_stance(h, dyn)
            except Unreachable as e:
                raise BadInput(f"{where}: controllers.balance.{key}: {e}") from None
    try:
        check_crawl_path(scenario)
    except PathRefused as e:
        raise BadInput(f"{where}: {e.key}: {e}") from None


def _video_field(name: str, text: str) -> dict:
    from wheelleg.viz.video import parse_size

    if name == "size":
        w, h = parse_size(text)
        return {"width_px": w, "height_px": h}
    if name == "fps":
        try:
            return {"fps": float(text)}
        except ValueError:
            raise ValueError(f"frame rate {text!r}: not a number") from None
    return {"camera": text}


def video_options(args: argparse.Namespace):
    """The run's `VideoOptions` from --video and the --video-* options (which imply
    it), or None for no video."""
    given = {"size": args.video_size, "fps": args.video_fps, "camera": args.video_camera}
    if not args.video and all(v is None for v in given.values()):
        return None
    os.environ.setdefault("MUJOCO_GL", "egl")
    from wheelleg.viz.video import VideoOptions

    options = VideoOptions()
    for name, text in given.items():
        if text is not None:
            try:
                options = replace(options, **_video_field(name, text))
            except ValueError as e:
                raise BadInput(f"--video-{name}: {e}") from None
    return options


def check_engine(engine: str, scenario) -> None:
    """Refuse, before any run folder exists, an engine that cannot run `scenario`."""
    from wheelleg.sim.engines import engine_problem

    problem = engine_problem(engine, scenario)
    if problem is not None:
        raise BadInput(problem)


def _seed(seed: int | None) -> int | None:
    """A scenario or campaign seed from the command line: None or >= 0."""
    if seed is not None and seed < 0:
        raise BadInput(f"--seed: must be at least 0, got {seed}")
    return seed


def _folder(path: Path, option: str) -> Path:
    """An output folder to create: refused when it, or a folder above it, is a file."""
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                what = "is" if p == path else f"is under {p}, which is"
                raise BadInput(f"{option} {path}: {what} a file, not a folder")
            break
    return path


def cmd_run(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario)
    seed = _seed(args.seed)
    preflight(scenario)
    check_engine(args.engine, scenario)
    video = video_options(args)
    if video is not None and args.engine != "mujoco":
        raise BadInput(f"--video: rendered by MuJoCo, so with --engine mujoco only "
                       f"(not {args.engine})")
    from wheelleg.eval.runner import run_scenario

    out = _folder(_run_folder(args, scenario.name), "--out")
    result = run_scenario(scenario, out, seed=seed, video=video or False,
                          realtime=args.realtime, plots=not args.no_plots, engine=args.engine)
    return _report(scenario.name, out, result)


def cmd_list(args: argparse.Namespace) -> int:
    from wheelleg.scenarios import builtin_descriptions

    for name, text in builtin_descriptions().items():
        print(f"{name:24s} {text}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from wheelleg.eval.runner import write_plots
    from wheelleg.eval.telemetry import read_telemetry

    run = Path(args.run_dir)
    metrics_path = run / "metrics.json"
    if not metrics_path.is_file():
        raise BadInput(f"{run}: not a run folder (no metrics.json)")
    scenario = _load(json.loads(metrics_path.read_text())["scenario"])
    write_plots(read_telemetry(run / "telemetry.parquet"), run / "plots", scenario)
    print(f"plots written to {run / 'plots'}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from wheelleg.export.model_files import menagerie_xml, model_spec, write_model_folder
    from wheelleg.robot.urdf import urdf_string

    out = Path(args.out)
    if args.format == "menagerie":
        if out.exists() and not out.is_dir():
            raise BadInput(f"{out}: not a folder (the menagerie format writes a folder)")
        paths = write_model_folder(out)
        print(f"model folder written to {out}: {', '.join(p.name for p in paths)}")
        return 0
    if out.is_dir():
        raise BadInput(f"{out}: a folder (the {args.format} format writes one file)")
    if not out.parent.is_dir():
        raise BadInput(f"{out}: no folder {out.parent} to write into")
    text = menagerie_xml(model_spec(scene=True)) if args.format == "mjcf" else urdf_string()
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as e:
        raise BadInput(f"{out}: cannot write ({e.strerror})") from None
    print(f"{args.format} written to {out}")
    return 0


EXPORT_FORMATS = {"rerun": ("rrd", "rerun", "rerun-sdk"), "mcap": ("mcap", "mcap", "mcap")}
"""--format -> (file suffix, module it needs, package that has it)."""


def cmd_export_run(args: argparse.Namespace) -> int:
    import importlib.util

    if args.format not in EXPORT_FORMATS:
        raise BadInput(f"--format: {args.format!r} is not one of {', '.join(EXPORT_FORMATS)}"
                       if args.format else f"--format: give one of {', '.join(EXPORT_FORMATS)}")
    suffix, module, package = EXPORT_FORMATS[args.format]
    if importlib.util.find_spec(module) is None:
        raise BadInput(f"--format {args.format}: needs the {package} package "
                       "(pip install 'wheelleg[export]')")
    try:
        rate = float(args.rate)
    except ValueError:
        raise BadInput(f"--rate: {args.rate!r} is not a number") from None
    from wheelleg.export.run_record import RunError, check_run_dir, load_run

    run = Path(args.run_dir)
    out = Path(args.out) if args.out else run / f"telemetry.{suffix}"
    try:
        check_run_dir(run)
        if not out.parent.is_dir():
            raise BadInput(f"{out}: no folder {out.parent} to write into")
        record = load_run(run, rate, args.scenario)
    except RunError as e:
        raise BadInput(str(e)) from None
    if args.format == "rerun":
        from wheelleg.export.rerun_log import write_rrd

        write_rrd(record, out)
    else:
        from wheelleg.export.mcap_log import write_mcap

        write_mcap(record, out)
    print(f"{args.format} written to {out} ({len(record.time_s)} samples, "
          f"{len(record.signals)} signals)")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from wheelleg.eval.replay import ReplayError, replay_run

    tolerances = {}
    for name in ("rtol", "atol"):
        try:
            tolerances[name] = float(getattr(args, name))
        except ValueError:
            raise BadInput(f"--{name}: {getattr(args, name)!r} is not a number") from None
        if not tolerances[name] >= 0.0:
            raise BadInput(f"--{name}: must be at least 0, got {getattr(args, name)}")
    out = Path(args.out) if args.out else None
    if out is not None and not out.parent.is_dir():
        raise BadInput(f"{out}: no folder {out.parent} to write into")
    scenario = _load(args.scenario) if args.scenario else None
    try:
        result = replay_run(Path(args.run_dir), scenario, out, **tolerances)
    except ReplayError as e:
        raise BadInput(str(e)) from None
    r = result.report
    if r["identical"]:
        how = ("bit for bit" if r["bit_identical"]
               else f"within rtol {r['rtol']:g}, atol {r['atol']:g}")
        print(f"{r['scenario']}: {r['cycles']} cycles replayed, commands identical {how}  "
              f"({result.path})")
    else:
        first = r["first_difference"]
        print(f"{r['scenario']}: commands DIFFER from t = {first['t_s']:.3f} s in "
              f"{r['cycles_differing']} of {r['cycles']} cycles  ({result.path})")
        for e in first["entries"][:5]:
            print(f"  {e['column']}: recorded {e['recorded']!r}, replayed {e['replayed']!r}")
    return result.exit_code


def _report(name: str, out: Path, result) -> int:
    m = result.metrics
    status = "ok" if result.exit_code == 0 else ("FAILED" if m["completed"] else "INCOMPLETE")
    print(f"{name}: {status}  ({out})")
    for e in m.get("expectations", []):
        mark = "ok  " if e["ok"] else "FAIL"
        print(f"  {mark} {e['name']}: {e['value']!r} (expected {e['bound']})")
    if "error" in m:
        print(f"  error: {m['error']} (see events.jsonl)")
    return result.exit_code


def _run_folder(args: argparse.Namespace, name: str) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path(args.out) if args.out else Path("runs") / f"{name}-{stamp}"


def _leave_past_glfw(code: int) -> NoReturn:
    """Exit with `code` once the viewer is closed and everything is written, without
    the interpreter's teardown: GLFW's segfaults at times under Xvfb here (exit 139
    instead of the run's status)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def cmd_view(args: argparse.Namespace) -> int:
    from wheelleg.eval.runner import prepare
    from wheelleg.viz.viewer import watch

    scenario = _load(args.scenario)
    preflight(scenario)
    loop = prepare(scenario, _seed(args.seed))
    watch(loop, round(scenario.duration_s / loop.robot.dt_s))
    _leave_past_glfw(0)


def cmd_teleop(args: argparse.Namespace) -> int:
    from wheelleg.eval.runner import run_scenario
    from wheelleg.operator.teleop import Teleop
    from wheelleg.viz.viewer import watch

    scenario = _load(args.scenario)
    preflight(scenario)
    out = _folder(_run_folder(args, scenario.name), "--out")
    teleop = Teleop()
    result = run_scenario(scenario, out, seed=_seed(args.seed),
                          drive=lambda loop, cycles: watch(loop, cycles, teleop))
    _leave_past_glfw(_report(scenario.name, out, result))


def cmd_campaign(args: argparse.Namespace) -> int:
    from wheelleg.eval.campaign import CampaignError, load_spec, run_campaign

    scenario = _load(args.scenario)
    seed = _seed(args.seed)
    preflight(scenario)
    check_engine(args.engine, scenario)
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else Path("runs") / f"campaign-{scenario.name}-{stamp}"
    try:
        spec = load_spec(args.randomize) if args.randomize else None
        result = run_campaign(scenario, args.trials, out, spec=spec, seed=seed,
                              backend=args.backend, workers=args.workers, address=args.address,
                              keep_telemetry=args.keep_telemetry, engine=args.engine)
    except CampaignError as e:
        raise BadInput(str(e)) from None
    s = result.summary
    ok, n = s["success"]["count"], s["trials_run"]
    lo, hi = s["success"]["wilson95"]
    stopped = "  STOPPED by Ctrl-C" if s["interrupted"] else ""
    print(f"{scenario.name}: {ok}/{n} trials succeeded ({100 * ok / max(n, 1):.1f} %, "
          f"Wilson 95 % {100 * lo:.1f}-{100 * hi:.1f} %) in {s['wall_time_s']:.0f} s, "
          f"{s['trials_per_min']:.1f} trials/min{stopped}  ({out})")
    for f in s["failures"][:20]:
        print(f"  FAIL trial {f['trial']} ({f['failed']}): {f['reproduce']}")
    if len(s["failures"]) > 20:
        print(f"  ... {len(s['failures']) - 20} more failures in {out / 'summary.json'}")
    if result.report is not None:
        print(f"  report: {result.report} ({result.report.with_suffix('.md').name} beside it)")
    return result.exit_code


def parser() -> argparse.ArgumentParser:
    from wheelleg import __version__
    from wheelleg.sim.engines import ENGINES

    p = argparse.ArgumentParser(prog="wheelleg", description=__doc__)
    p.add_argument("--version", action="version", version=f"wheelleg {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scenario and write its run folder")
    r.add_argument("scenario", help="built-in name (see `wheelleg list`) or YAML path")
    r.add_argument("--out", help="run folder (default runs/<scenario>-<timestamp>)")
    r.add_argument("--seed", type=int, help="override the scenario's seed")
    r.add_argument("--video", action="store_true", help="also write video.mp4")
    r.add_argument("--video-size", metavar="WxH",
                   help="video frame size in pixels (default 640x480); implies --video")
    r.add_argument("--video-fps", metavar="FPS",
                   help="video frames per simulated second (default 30); implies --video")
    r.add_argument("--video-camera", metavar="VIEW",
                   help="chase (default: behind the robot, following it), side or top; "
                        "implies --video")
    r.add_argument("--engine", default="mujoco", choices=ENGINES,
                   help="physics engine: mujoco (default) or pybullet (docs/engines.md)")
    r.add_argument("--realtime", action="store_true", help="pace the run at wall-clock speed")
    r.add_argument("--no-plots", action="store_true",
                   help="skip plots/ (`wheelleg plot RUN` draws them later)")
    r.set_defaults(func=cmd_run)
    sub.add_parser("list", help="list the built-in scenarios").set_defaults(func=cmd_list)
    pl = sub.add_parser("plot", help="redraw the figures of a run folder")
    pl.add_argument("run_dir")
    pl.set_defaults(func=cmd_plot)
    model = sub.add_parser("model", help="robot model tools")
    msub = model.add_subparsers(dest="model_command", required=True)
    ex = msub.add_parser("export", help="write the robot model: a folder in MuJoCo "
                                       "Menagerie's layout, or one MJCF or URDF file")
    ex.add_argument("--format", choices=("menagerie", "mjcf", "urdf"), default="menagerie",
                    help="menagerie (default): OUT/bhr_w.xml, scene.xml, bhr_w.urdf, "
                         "README.md; mjcf: robot and scene in one file; urdf")
    ex.add_argument("out", help="folder (menagerie) or file to write")
    ex.set_defaults(func=cmd_export)
    xr = sub.add_parser("export", help="a run's telemetry for Rerun (.rrd) or Foxglove "
                                       "(.mcap): pose, CoM, modes, events, signals")
    xr.add_argument("run_dir", help="run folder (written by `wheelleg run`)")
    xr.add_argument("--format", help="rerun or mcap")
    xr.add_argument("--out", help="file to write (default RUN_DIR/telemetry.rrd or .mcap)")
    xr.add_argument("--rate", default="100",
                    help="samples per simulated second (default 100; the telemetry has 1000)")
    xr.add_argument("--scenario", help="the run's scenario, a built-in name or YAML path "
                                       "(default: the one named in metrics.json)")
    xr.set_defaults(func=cmd_export_run)
    rp = sub.add_parser("replay", help="run today's controllers on a recorded run's "
                                       "observations and compare their commands")
    rp.add_argument("run_dir", help="run folder (written by `wheelleg run`)")
    rp.add_argument("--scenario", help="replay with this scenario (a built-in name or YAML "
                                       "path: another tuning) instead of the run's own")
    rp.add_argument("--out", help="report file (default RUN_DIR/replay.json)")
    rp.add_argument("--rtol", default="1e-12", help="relative tolerance (default 1e-12)")
    rp.add_argument("--atol", default="1e-12", help="absolute tolerance (default 1e-12)")
    rp.set_defaults(func=cmd_replay)
    v = sub.add_parser("view", help="watch a scenario in the live viewer, in real time "
                                    "(the window stays open at the end; needs a display)")
    v.add_argument("scenario")
    v.add_argument("--seed", type=int)
    v.set_defaults(func=cmd_view)
    from wheelleg.operator.teleop import KEY_HELP

    t = sub.add_parser("teleop", help="drive the robot from the keyboard in the live viewer "
                                      "(needs a display); writes a run folder",
                       description=f"Keys: {KEY_HELP}.")
    t.add_argument("scenario", nargs="?", default="teleop",
                   help="built-in name or YAML path (default: teleop, flat ground and a "
                        "tunnel, 600 s)")
    t.add_argument("--seed", type=int)
    t.add_argument("--out", help="run folder (default runs/<scenario>-<timestamp>)")
    t.set_defaults(func=cmd_teleop)
    c = sub.add_parser("campaign", help="run a scenario many times with randomized "
                                        "perturbations (docs/campaigns.md)")
    c.add_argument("scenario", help="built-in name (see `wheelleg list`) or YAML path")
    c.add_argument("--trials", type=int, required=True, help="number of trials")
    c.add_argument("--randomize", metavar="FILE",
                   help="randomization spec YAML (default: the built-in spec)")
    c.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray")
    c.add_argument("--address", help="Ray cluster address (default: a local Ray instance)")
    c.add_argument("--workers", type=int,
                   help="trials at once (default: CPU count, or the Ray cluster's CPUs)")
    c.add_argument("--out", help="campaign folder (default runs/campaign-<scenario>-<timestamp>)")
    c.add_argument("--seed", type=int, help="campaign seed (default: the scenario's seed)")
    c.add_argument("--engine", default="mujoco", choices=ENGINES,
                   help="physics engine of every trial: mujoco (default) or pybullet")
    c.add_argument("--keep-telemetry", action="store_true",
                   help="keep every trial's telemetry (default: failing trials' only)")
    c.set_defaults(func=cmd_campaign)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except BadInput as e:
        print(f"wheelleg: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
