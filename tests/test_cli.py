"""The command line: bad input is one line and exit 2; a run writes the whole folder."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from wheelleg.cli import main
from wheelleg.eval.telemetry import read_telemetry

VALID = """\
description: a short passive run
duration_s: 0.2
robot:
  initial: {mode: passive, pose: stand}
expectations:
  - {metric: fell, equals: false}
"""

BAD = {
    "unknown_key.yaml": (VALID + "colour: red\n", "colour: unknown key"),
    "wrong_type.yaml": (VALID.replace("0.2", "soon"), "duration_s:"),
    "zero_duration.yaml": (VALID.replace("0.2", "0"), "duration_s:"),
    "negative_clearance.yaml": (VALID + "world:\n  tunnels:\n    - {clearance_m: -0.5, "
                                "width_m: 0.8, segments: [{straight_m: 1.0}]}\n",
                                "world.tunnels[0].clearance_m:"),
    "negative_friction.yaml": (VALID + "world: {ground: {friction: -0.1}}\n",
                               "world.ground.friction:"),
    "malformed.yaml": ("description: [unclosed\nduration_s: 1\n", "malformed YAML"),
    "zero_handover.yaml": (VALID + "controllers: {standup: {handover: {com_x_m: 0}}}\n",
                           "controllers.standup.handover.com_x_m:"),
    "negative_handover_rate.yaml": (
        VALID + "controllers: {standup: {handover: {pitch_rate_radps: -0.1}}}\n",
        "controllers.standup.handover.pitch_rate_radps:"),
    "autonomy_blind.yaml": (VALID + "autonomy: {enabled: true}\n", "sensors.rangefinders:"),
    "sensor_inside.yaml": (VALID + "sensors:\n  rangefinders: [{body: torso, pos_m: [0, 0, "
                           "0.3]}]\n", "sensors.rangefinders[0].pos_m: inside the robot"),
}


def _run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_scenario_file_is_one_line_and_exit_2(tmp_path, capsys, name):
    text, expected = BAD[name]
    path = tmp_path / name
    path.write_text(text)
    out = tmp_path / "run"
    code, _, err = _run_cli(["run", str(path), "--out", str(out)], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert str(path) in lines[0] and expected in lines[0]
    assert not out.exists()


def test_missing_file_and_unknown_name(tmp_path, capsys):
    code, _, err = _run_cli(["run", str(tmp_path / "nope.yaml")], capsys)
    assert code == 2 and "nope.yaml" in err and "not found" in err
    code, _, err = _run_cli(["run", "no_such_scenario"], capsys)
    assert code == 2 and "unknown scenario" in err and "passive_fall" in err


def test_unreachable_start_is_refused_before_any_run_folder(tmp_path, capsys):
    path = tmp_path / "low.yaml"
    path.write_text("description: too low\nduration_s: 1\n"
                    "robot: {initial: {mode: hold, pose: crawl, torso_height_m: 0.05}}\n")
    out = tmp_path / "run"
    code, _, err = _run_cli(["run", str(path), "--out", str(out)], capsys)
    assert code == 2
    assert "robot.initial.torso_height_m" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_tunnel_tighter_than_the_robot_turns_is_refused_before_any_run(tmp_path, capsys):
    path = tmp_path / "tight.yaml"
    path.write_text(
        "description: too tight\nduration_s: 30\n"
        "world: {tunnels: [{start: {x_m: 1.2}, clearance_m: 0.6, width_m: 0.8, segments: "
        "[{straight_m: 2.0}, {arc_radius_m: 1.8, angle_deg: 90.0}, {straight_m: 1.0}]}]}\n"
        "robot: {initial: {mode: crawl, torso_height_m: 0.47}}\n"
        "operator: {path: {follow_tunnel: 0, speed_mps: 0.35}}\n")
    out = tmp_path / "run"
    for command in (["run", str(path), "--out", str(out)],
                    ["campaign", str(path), "--trials", "2", "--out", str(out)]):
        code, _, err = _run_cli(command, capsys)
        assert code == 2 and len(err.strip().splitlines()) == 1
        assert err.startswith(f"wheelleg: {path}: world.tunnels[0].segments[1].arc_radius_m: "
                              "the 1.8 m curve needs a 2.65 m turn")
        assert "no tighter than 3.04 m" in err
        assert not out.exists()


def test_no_traceback_from_the_console_script(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("description: x\nduration_s: 1\nrobot: {initial: {mode: flying}}\n")
    proc = subprocess.run([sys.executable, "-m", "wheelleg.cli", "run", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "robot.initial.mode" in proc.stderr


def test_run_folder_has_every_artifact(tmp_path, capsys):
    path = tmp_path / "short.yaml"
    path.write_text(VALID)
    out = tmp_path / "run"
    code, _, _ = _run_cli(["run", str(path), "--out", str(out), "--seed", "3"], capsys)
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("scenario", "seed", "completed", "success", "fell", "sim_time_s", "wall_time_s",
                "realtime_factor", "control_cycle_us", "body_contacts", "modes", "expectations"):
        assert key in metrics
    assert metrics["seed"] == 3 and metrics["completed"] is True
    assert set(metrics["control_cycle_us"]) == {"p50", "p99", "max"}
    assert metrics["sim_time_s"] == pytest.approx(0.2)
    assert code == (0 if metrics["success"] else 1)
    tel = read_telemetry(out / "telemetry.parquet")
    assert len(tel["time_s"]) == 200
    assert np.all(np.diff(tel["time_s"]) > 0)
    assert (out / "events.jsonl").exists()
    assert sorted(p.name for p in (out / "plots").glob("*.png"))


def test_sigterm_leaves_readable_telemetry_and_incomplete_metrics(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(VALID.replace("0.2", "60"))
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "wheelleg.cli", "run", str(path),
                             "--out", str(out)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list((out / "telemetry.parquet").glob("part-*.parquet")):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False and metrics["success"] is False
    tel = read_telemetry(out / "telemetry.parquet")
    assert 1000 <= len(tel["time_s"]) < 60000
    assert metrics["sim_time_s"] == pytest.approx(tel["time_s"][-1], abs=2e-3)
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert any("SIGTERM" in e["message"] for e in events)


def test_model_export_round_trips(tmp_path, capsys):
    import mujoco
    import pinocchio as pin

    folder, mjcf, urdf = tmp_path / "bhr_w", tmp_path / "bhr_w.xml", tmp_path / "bhr_w.urdf"
    assert main(["model", "export", str(folder)]) == 0
    assert main(["model", "export", "--format", "mjcf", str(mjcf)]) == 0
    assert main(["model", "export", "--format", "urdf", str(urdf)]) == 0
    for path in (folder / "scene.xml", mjcf):
        m = mujoco.MjModel.from_xml_path(str(path))
        assert m.body_mass.sum() == pytest.approx(55.0) and m.nu == 14 and m.nkey == 4
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    assert pin.computeTotalMass(model) == pytest.approx(55.0)
    capsys.readouterr()


@pytest.mark.parametrize("args, expected", [
    (["--format", "mjcf", "{tmp}"], "a folder"),
    (["{tmp}/file.txt"], "not a folder"),
    (["--format", "urdf", "{tmp}/missing/bhr_w.urdf"], "no folder"),
])
def test_model_export_bad_target_is_one_line_and_exit_2(tmp_path, capsys, args, expected):
    (tmp_path / "file.txt").write_text("x")
    code, _, err = _run_cli(["model", "export", *[a.format(tmp=tmp_path) for a in args]],
                            capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and expected in err


def test_list_shows_builtins(capsys):
    assert main(["list"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert {"passive_fall", "crawl_rest"} <= set(names)
    for name in names:
        builtin = Path(__file__).parents[1] / "src/wheelleg/scenarios/builtin"
        assert (builtin / f"{name}.yaml").exists()


def _video(tmp_path, *options: str) -> np.ndarray:
    import imageio.v3 as iio

    path = tmp_path / "short.yaml"
    path.write_text(VALID.replace("0.2", "0.5"))
    out = tmp_path / "run"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    proc = subprocess.run([sys.executable, "-m", "wheelleg.cli", "run", str(path), "--out",
                           str(out), "--no-plots", *options], env=env, capture_output=True,
                          text=True)
    assert proc.returncode in (0, 1), proc.stderr
    assert "video" not in proc.stderr  # no progress bar when stderr is not a terminal
    return iio.imread(out / "video.mp4")


def _has_overlay(frame: np.ndarray) -> bool:
    """White text on a black box in the top left corner."""
    h, w = frame.shape[:2]
    corner = frame[: h // 12, : w // 4].mean(axis=2)
    return (corner < 40).mean() > 0.5 and (corner > 200).mean() > 0.02


def test_video_is_rendered_headless(tmp_path):
    frames = _video(tmp_path, "--video")
    assert frames.shape[0] == 16 and frames.shape[1:] == (480, 640, 3)  # 30 fps for 0.5 s
    assert frames[-1].std() > 10  # a rendered scene, not a blank frame
    assert _has_overlay(frames[-1])


def test_video_options_set_size_rate_and_camera(tmp_path):
    frames = _video(tmp_path, "--video-size", "320x240", "--video-fps", "10",
                    "--video-camera", "top")
    assert frames.shape[0] == 6 and frames.shape[1:] == (240, 320, 3)
    # Seen from above, the checkered floor fills the frame: no black sky anywhere.
    assert (frames[-1][frames.shape[1] // 4:].max(axis=2) < 20).mean() < 0.01
    assert _has_overlay(frames[-1])


@pytest.mark.parametrize("option, value, expected", [
    ("--video-size", "640", "--video-size: size '640'"),
    ("--video-size", "8x8", "--video-size: size 8x8"),
    ("--video-fps", "fast", "--video-fps: frame rate 'fast'"),
    ("--video-fps", "0", "--video-fps: frame rate 0"),
    ("--video-camera", "drone", "--video-camera: camera 'drone'"),
])
def test_bad_video_option_is_one_line_and_exit_2(tmp_path, capsys, option, value, expected):
    path = tmp_path / "short.yaml"
    path.write_text(VALID)
    out = tmp_path / "run"
    code, _, err = _run_cli(["run", str(path), "--out", str(out), option, value], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and expected in err
    assert not out.exists()


def test_a_second_run_into_the_same_folder_replaces_the_first(tmp_path, capsys):
    path = tmp_path / "short.yaml"
    out = tmp_path / "run"
    path.write_text(VALID.replace("0.2", "1.5"))
    main(["run", str(path), "--out", str(out)])
    path.write_text(VALID)
    main(["run", str(path), "--out", str(out)])
    capsys.readouterr()
    tel = read_telemetry(out / "telemetry.parquet")
    assert len(tel["time_s"]) == 200 and tel["time_s"][-1] < 0.2


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_an_expectation_on_a_metric_the_run_will_not_report_is_refused_at_load(tmp_path,
                                                                               capsys):
    path = tmp_path / "typo.yaml"
    path.write_text(VALID + "  - {metric: body_contact, max: 0}\n")
    out = tmp_path / "run"
    code, _, err = _run_cli(["run", str(path), "--out", str(out)], capsys)
    line = _one_line(err)
    assert code == 2 and not out.exists()
    assert str(path) in line and "expectations[1].metric" in line
    assert "did you mean 'body_contacts'?" in line
    # A real metric, but of another kind of scenario (this one has no tunnel).
    path.write_text(VALID + "  - {metric: passed, equals: true}\n")
    code, _, err = _run_cli(["run", str(path), "--out", str(out)], capsys)
    assert code == 2 and "'passed' is not a metric of this scenario" in _one_line(err)
    # The campaign refuses it too, before any folder.
    code, _, err = _run_cli(["campaign", str(path), "--trials", "1", "--out", str(out)], capsys)
    assert code == 2 and "'passed'" in _one_line(err) and not out.exists()


@pytest.mark.parametrize("command", [["run"], ["campaign", "--trials", "1"]])
def test_a_negative_seed_is_one_line_and_no_folder(tmp_path, capsys, command):
    path = tmp_path / "short.yaml"
    path.write_text(VALID)
    out = tmp_path / "run"
    code, _, err = _run_cli([command[0], str(path), *command[1:], "--out", str(out),
                             "--seed", "-1"], capsys)
    assert code == 2 and "--seed" in _one_line(err) and not out.exists()


def test_output_paths_that_cannot_be_written_are_one_line(tmp_path, capsys):
    path = tmp_path / "short.yaml"
    path.write_text(VALID)
    file = tmp_path / "a_file"
    file.write_text("not a folder")
    for out in (file, file / "run"):
        code, _, err = _run_cli(["run", str(path), "--out", str(out)], capsys)
        assert code == 2 and "a file, not a folder" in _one_line(err)
    assert file.read_text() == "not a folder"
    missing = tmp_path / "no" / "such" / "bhr_w.urdf"
    code, _, err = _run_cli(["model", "export", "--format", "urdf", str(missing)], capsys)
    assert code == 2 and "no folder" in _one_line(err) and not missing.parent.exists()
    code, _, err = _run_cli(["model", "export", "--format", "mjcf", str(tmp_path)], capsys)
    assert code == 2 and "a folder (the mjcf format writes one file)" in _one_line(err)


def test_version_and_python_dash_m():
    from wheelleg import __version__

    for args in (["-m", "wheelleg", "--version"], ["-m", "wheelleg.cli", "--version"]):
        proc = subprocess.run([sys.executable, *args], capture_output=True, text=True)
        assert proc.returncode == 0 and proc.stdout.strip() == f"wheelleg {__version__}"
    proc = subprocess.run([sys.executable, "-m", "wheelleg", "list"], capture_output=True,
                          text=True)
    assert proc.returncode == 0 and "passive_fall" in proc.stdout


def test_teleop_help_has_the_key_map_and_a_bad_scenario_is_exit_2(tmp_path, capsys):
    from wheelleg.operator.teleop import KEY_HELP

    with pytest.raises(SystemExit) as stop:
        main(["teleop", "--help"])
    assert stop.value.code == 0
    assert " ".join(KEY_HELP.split()) in " ".join(capsys.readouterr().out.split())
    out = tmp_path / "run"
    code, _, err = _run_cli(["teleop", "no_such_scenario", "--out", str(out)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "unknown scenario" in err
    assert not out.exists()
