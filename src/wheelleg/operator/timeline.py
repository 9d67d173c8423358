"""The scripted operator: a timeline of setpoints and mode requests.

Plays the role of the paper's remote operator (Section 5): at each entry's time the
given setpoints move, linearly over the entry's ramp, to their new values; the others
keep theirs. A mode request is issued once, at its time.
"""

from __future__ import annotations

from math import radians
from typing import Protocol

from wheelleg.control.types import OperatorCommand, Request

SETPOINTS = ("v_mps", "yaw_rate_radps", "com_height_m", "torso_height_m", "hip_roll_rad")
"""Operator setpoints, as fields of `OperatorCommand`."""


class Entry(Protocol):
    """What the operator reads of a timeline entry (see the scenario schema)."""

    t_s: float
    ramp_s: float
    request: str | None


Ramp = tuple[float, float, float | None, float]
"""A setpoint's move: from t0 [s] to t1 [s], from its value then (None: none yet, so
it jumps) to the entry's."""


def _entry_value(entry: Entry, name: str) -> float | None:
    if name == "hip_roll_rad":
        deg = getattr(entry, "hip_roll_deg", None)
        return None if deg is None else radians(deg)
    return getattr(entry, name, None)


class Timeline:
    """Setpoints and requests over time, from a scenario's operator timeline."""

    def __init__(self, entries: list[Entry], initial: OperatorCommand | None = None) -> None:
        initial = initial or OperatorCommand()
        self._setpoints: list[tuple[str, float | None, list[Ramp]]] = []
        """Each setpoint's name, initial value and ramps, as plain tuples: `at` runs every
        control cycle, and attribute reads were most of its cost."""
        for name in SETPOINTS:
            value = start = getattr(initial, name)
            ramps = []
            for e in entries:
                target = _entry_value(e, name)
                if target is None:
                    continue
                ramps.append((e.t_s, e.t_s + e.ramp_s, value, target))
                value = target
            self._setpoints.append((name, start, ramps))
        self._requests = [(e.t_s, Request(e.request)) for e in entries if e.request is not None]
        self._next_request = 0

    def at(self, t_s: float) -> OperatorCommand:
        """The operator's command at time `t_s` [s]; a request appears in exactly one
        command, the first at or after its time."""
        values = {}
        for name, value, ramps in self._setpoints:
            for t0, t1, start, end in ramps:
                if t_s < t0:
                    break
                if t_s >= t1 or start is None:
                    value = end
                else:
                    value = start + (end - start) * (t_s - t0) / (t1 - t0)
            values[name] = value
        cmd = OperatorCommand(**values)
        if cmd.v_mps is None:
            cmd.v_mps = 0.0
        if cmd.yaw_rate_radps is None:
            cmd.yaw_rate_radps = 0.0
        pending = self._requests[self._next_request:self._next_request + 1]
        if pending and pending[0][0] <= t_s:
            cmd.request = self._requests[self._next_request][1]
            self._next_request += 1
        return cmd
