"""The run's progress line: simulated time, real-time factor and mode on a terminal,
nothing otherwise; and `wheelleg run` on a real pseudo-terminal."""

from __future__ import annotations

import fcntl
import io
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import time

from wheelleg.eval.runner import prepare
from wheelleg.loop import Progress
from wheelleg.scenarios import Scenario

SCENARIO = Scenario.model_validate({
    "description": "balance, then drive", "duration_s": 0.6,
    "robot": {"initial": {"mode": "balance", "pose": "stand"}},
    "operator": {"timeline": [{"t_s": 0.1, "v_mps": 0.3, "ramp_s": 0.2}]}})


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def _run(stream: io.StringIO, **kwargs) -> None:
    loop = prepare(SCENARIO)
    progress = Progress(SCENARIO.duration_s, stream, **kwargs)
    loop.after_step.append(progress)
    assert loop.run(600) == 600
    progress.close()


def test_progress_shows_time_speed_and_mode_on_a_terminal():
    out = Terminal()
    _run(out, delay_s=0.0, every_s=0.1)
    text = out.getvalue()
    lines = [line for line in re.split(r"[\r\n]", text) if "simulated" in line]
    assert lines, text
    last = lines[-1]
    assert re.search(r"0\.6/0\.6 s simulated", last), last
    assert re.search(r"\d+\.\d\dx real time, balance", last), last
    # Updated every 0.1 s of simulated time, not every cycle.
    assert 4 <= len(lines) <= 12


def test_progress_is_quiet_off_a_terminal_and_on_short_runs():
    out = io.StringIO()  # a file or a pipe
    _run(out, delay_s=0.0)
    assert out.getvalue() == ""
    out = Terminal()
    _run(out, delay_s=60.0)  # a run shorter than the delay
    assert "simulated" not in out.getvalue()


def test_wheelleg_run_shows_progress_on_a_terminal_only(tmp_path):
    """`wheelleg run` with stderr on a pseudo-terminal shows the progress line (the
    run lasts well over its 1 s delay); with stderr on a pipe it does not."""
    cmd = [sys.executable, "-m", "wheelleg.cli", "run", "passive_fall", "--no-plots"]
    master, slave = pty.openpty()
    # A terminal has a size; a fresh pseudo-terminal's is 0 x 0, where tqdm draws nothing.
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    proc = subprocess.Popen([*cmd, "--out", str(tmp_path / "tty")], stdout=subprocess.DEVNULL,
                            stderr=slave)
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 1.0)
        if ready:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            seen += chunk
        elif proc.poll() is not None:
            break
    os.close(master)
    assert proc.wait() == 0  # passive_fall falls, as its expectation says
    text = seen.decode(errors="replace")
    assert re.search(r"s simulated .*x real time, passive", text), text
    piped = subprocess.run([*cmd, "--out", str(tmp_path / "pipe")], capture_output=True,
                           text=True)
    assert "simulated" not in piped.stderr
