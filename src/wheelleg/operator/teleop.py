"""The operator at the keyboard: key presses in, an `OperatorCommand` each cycle out.

Like a gamepad's dead-man switch, a motion key (speed, turn) commands only while it is
held: each press, and each of the keyboard's auto-repeats while the key stays down,
keeps its command alive for `hold_s`; released, the command expires and the robot
stops. The stop key zeroes every motion command at once. Height keys move the CoM
height (balancing) or the torso height (crawling) by a step per press, and keep it;
mode keys issue their request once, on the next cycle. Unknown keys are ignored.

Keys come from another thread (the viewer's), stamped by the caller with the robot's
clock; `at(t_s)` (the run loop's operator interface) takes in every key pressed up to
`t_s`, so a press reaches the controller on the next control cycle.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from wheelleg.control.types import OperatorCommand, Request


@dataclass(frozen=True)
class TeleopConfig:
    """Tuning of the keyboard operator (assumed values, each with its reason)."""

    speed_mps: float = 0.6
    """Speed while a drive key is held [m/s]: the mission's balanced cruise is 1 m/s,
    crawling 0.3 m/s (the crawl controller caps it by its own limits)."""
    yaw_rate_radps: float = 0.6
    """Yaw rate while a turn key is held [rad/s]."""
    hold_s: float = 0.6
    """How long a press keeps its motion command alive [s]: longer than a keyboard's
    delay before auto-repeat (typically 0.5 s), so a held key drives without a gap,
    and a released one stops the robot within 0.6 s."""
    height_step_m: float = 0.02
    """CoM or torso height change per press of a height key [m]."""
    com_height_m: float = 0.72
    """Balanced CoM height the height keys start from [m] (the standing pose)."""
    torso_height_m: float = 0.35
    """Crawling torso height the height keys start from [m] (the crawl's default)."""


MOTION_KEYS: dict[str, tuple[float, float]] = {
    "W": (1.0, 0.0), "S": (-1.0, 0.0), "A": (0.0, 1.0), "D": (0.0, -1.0)}
"""Drive keys: (speed, yaw rate) as fractions of the configured ones (A turns left)."""
HEIGHT_KEYS: dict[str, float] = {"R": 1.0, "F": -1.0}
"""Height keys: up (R) and down (F), one step a press."""
MODE_KEYS: dict[str, Request] = {"K": Request.KNEEL, "C": Request.CRAWL,
                                 "T": Request.STAND, "X": Request.SAFE}
"""Mode keys: kneel, crawl (from kneeling), stand, safe."""
STOP_KEY = " "
"""Space zeroes every motion command at once."""

KEY_HELP = ("W/S drive forward/back, A/D turn left/right (held: released, they stop "
            "within hold_s), R/F CoM or torso height up/down, K kneel, C crawl, T stand, "
            "X safe, space stop")
"""The key map, for `--help`, the README and the screen."""


class Teleop:
    """The keyboard operator: `press(key, t_s)` from any thread, `at(t_s)` each cycle."""

    def __init__(self, config: TeleopConfig | None = None) -> None:
        self.config = config or TeleopConfig()
        self._lock = threading.Lock()
        self._pending: list[tuple[float, str]] = []
        self._until: dict[str, float] = {}
        """Each motion key: when its command expires [s]."""
        self._com_height_m = self.config.com_height_m
        self._torso_height_m = self.config.torso_height_m
        self._height_set = False
        self.last_key: str | None = None
        """The last key taken in (for the screen)."""

    def press(self, key: str, t_s: float) -> None:
        """A key went down (or auto-repeated) at robot time `t_s` [s]; thread-safe."""
        with self._lock:
            self._pending.append((t_s, key.upper()))

    def at(self, t_s: float) -> OperatorCommand:
        """The command for the cycle at `t_s` [s], with every key pressed until then."""
        with self._lock:
            due = [k for k in self._pending if k[0] <= t_s]
            self._pending = [k for k in self._pending if k[0] > t_s]
        request = None
        c = self.config
        for t_key, key in due:
            if key == STOP_KEY:
                self._until.clear()
            elif key in MOTION_KEYS:
                self._until[key] = t_key + c.hold_s
            elif key in HEIGHT_KEYS:
                self._com_height_m += HEIGHT_KEYS[key] * c.height_step_m
                self._torso_height_m += HEIGHT_KEYS[key] * c.height_step_m
                self._height_set = True
            elif key in MODE_KEYS:
                request = MODE_KEYS[key]
            else:
                continue
            self.last_key = key
        held = [key for key, until in self._until.items() if until > t_s]
        v = sum(MOTION_KEYS[k][0] for k in held) * c.speed_mps
        w = sum(MOTION_KEYS[k][1] for k in held) * c.yaw_rate_radps
        return OperatorCommand(
            v_mps=v, yaw_rate_radps=w,
            com_height_m=self._com_height_m if self._height_set else None,
            torso_height_m=self._torso_height_m if self._height_set else None,
            request=request)
