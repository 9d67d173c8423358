"""The flat vectors of the Gymnasium environment: its observation is the robot's
`Observation` and the operator's setpoints, its action the drives' `Command`, each laid
out field after field.

The layouts are derived from the dataclasses themselves (their fields, in order, and
the unit each field's docstring gives), so they follow the robot interface rather than
restate it; `docs/gym.md` prints them and a test holds the page to them. Every slice is
float64: a policy that reads the observation back (`unflatten_observation`) sees
exactly what the robot reported.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from functools import cache
from math import prod

import numpy as np

from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.scenarios.controllers import field_docs

SETPOINTS = ("v_mps", "yaw_rate_radps")
"""The operator's setpoints in the observation (`OperatorCommand` fields): the commands
a policy must follow. The environments' scenarios set no other."""
OPERATOR_PREFIX = "operator."
"""Prefix of the operator's slots' names."""


@dataclass(frozen=True)
class Slot:
    """One named field in a flat vector."""

    name: str
    """The field's name (`operator.` + an `OperatorCommand` field for the setpoints)."""
    start: int
    """Index of its first entry."""
    shape: tuple[int, ...]
    """Its shape in the dataclass: () a number, (3,) a vector, (2, 3) per ankle."""
    unit: str
    """Its unit, from the field's docstring ("-" for none)."""
    doc: str
    """The field's docstring, on one line."""

    @property
    def size(self) -> int:
        """Entries in the flat vector."""
        return prod(self.shape)

    @property
    def slice(self) -> slice:
        """Where it is in the flat vector."""
        return slice(self.start, self.start + self.size)


@dataclass(frozen=True)
class Layout:
    """The slots of a flat vector, in order."""

    slots: tuple[Slot, ...]
    parts: tuple[tuple[str, slice, tuple[int, ...]], ...] = dataclasses.field(
        init=False, repr=False, compare=False)
    """(name, slice, shape) of each slot: what the per-step copies loop over."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "parts", tuple((s.name, s.slice, s.shape) for s in self.slots))

    @property
    def size(self) -> int:
        """Length of the flat vector."""
        return self.slots[-1].start + self.slots[-1].size if self.slots else 0

    def __getitem__(self, name: str) -> Slot:
        for slot in self.slots:
            if slot.name == name:
                return slot
        raise KeyError(f"no slot {name!r} (slots: {', '.join(s.name for s in self.slots)})")

    def markdown(self) -> str:
        """The layout as a Markdown table (docs/gym.md)."""
        rows = ["| index | name | shape | unit | what |", "|---|---|---|---|---|"]
        for s in self.slots:
            index = str(s.start) if s.size == 1 else f"{s.start}-{s.start + s.size - 1}"
            shape = "scalar" if not s.shape else "x".join(map(str, s.shape))
            rows.append(f"| {index} | `{s.name}` | {shape} | {s.unit} | {s.doc} |")
        return "\n".join(rows)


_UNIT = re.compile(r"\[([^\]]+)\]")


def _slot(name: str, start: int, shape: tuple[int, ...], doc: str) -> Slot:
    found = _UNIT.search(doc)
    return Slot(name, start, shape, found.group(1) if found else "-", doc)


def _layout(fields: list[tuple[str, tuple[int, ...], str]]) -> Layout:
    slots, start = [], 0
    for name, shape, doc in fields:
        slots.append(_slot(name, start, shape, doc))
        start += slots[-1].size
    return Layout(tuple(slots))


NOT_FLAT = ("range_scans",)
"""`Observation` fields left out of the flat observation: the rangefinders' scans (how
many there are is the scenario's; the environments' tasks carry none)."""


def observation_layout(sample: Observation) -> Layout:
    """The observation's layout: every `Observation` field in order but `NOT_FLAT`
    (shapes those of `sample`, a robot's observation), then the operator's `SETPOINTS`."""
    docs = field_docs(Observation)
    command_docs = field_docs(OperatorCommand)
    return _layout([(f.name, np.shape(getattr(sample, f.name)), docs[f.name])
                    for f in dataclasses.fields(Observation) if f.name not in NOT_FLAT]
                   + [(OPERATOR_PREFIX + name, (), command_docs[name]) for name in SETPOINTS])


@cache
def action_layout() -> Layout:
    """The action's layout: every `Command` field in order, one entry per actuated joint
    (`wheelleg.robot.joints` order)."""
    docs = field_docs(Command)
    return _layout([(f.name, (N_ACTUATED,), docs[f.name]) for f in dataclasses.fields(Command)])


def action_bounds(params: RobotParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """The action space's (low, high): each drive's torque limit for the feed-forward,
    the joint range for the position target (unbounded for the wheels, which turn on),
    the no-load speed for the velocity target, and non-negative gains. The drives clip
    any command to their limits, as a real robot's would: the bounds say what a command
    can usefully ask, and the environment does not clip."""
    joints = params.actuated_joints
    tau = np.array([j.torque_max_nm for j in joints])
    speed = np.array([j.speed_max_radps for j in joints])
    inf = np.full(N_ACTUATED, np.inf)
    per_field = {
        "tau_ff": (-tau, tau),
        "q_ref": (np.array([j.range_rad[0] for j in joints]),
                  np.array([j.range_rad[1] for j in joints])),
        "dq_ref": (-speed, speed),
        "kp": (np.zeros(N_ACTUATED), inf),
        "kd": (np.zeros(N_ACTUATED), inf),
    }
    layout = action_layout()
    low, high = np.empty(layout.size), np.empty(layout.size)
    for slot in layout.slots:
        low[slot.slice], high[slot.slice] = per_field[slot.name]
    return low, high


def flatten_observation(layout: Layout, observation: Observation,
                        command: OperatorCommand) -> np.ndarray:
    """The flat observation of what the robot reports and what the operator asks."""
    out = np.empty(layout.size)
    for name, where, _ in layout.parts:
        if name.startswith(OPERATOR_PREFIX):
            out[where] = getattr(command, name[len(OPERATOR_PREFIX):])
        else:
            out[where] = np.ravel(getattr(observation, name))
    return out


def unflatten_observation(layout: Layout, x: np.ndarray) -> tuple[Observation, OperatorCommand]:
    """The `Observation` and the operator's command (its setpoints; no request) that a
    flat observation holds."""
    x = np.asarray(x, dtype=float)
    if x.shape != (layout.size,):
        raise ValueError(f"observation of shape {x.shape}: expected ({layout.size},)")
    fields, setpoints = {}, {}
    for name, where, shape in layout.parts:
        value = float(x[where.start]) if not shape else x[where].reshape(shape)
        if name.startswith(OPERATOR_PREFIX):
            setpoints[name[len(OPERATOR_PREFIX):]] = value
        else:
            fields[name] = value
    return Observation(**fields), OperatorCommand(**setpoints)


def command_from_action(action: np.ndarray) -> Command:
    """The drives' `Command` a flat action holds (copied: the caller may reuse it)."""
    layout = action_layout()
    a = np.asarray(action, dtype=float)
    if a.shape != (layout.size,):
        raise ValueError(f"action of shape {a.shape}: expected ({layout.size},)")
    return Command(**{name: a[where].copy() for name, where, _ in layout.parts})


def action_from_command(command: Command) -> np.ndarray:
    """The flat action of a `Command`."""
    return np.concatenate([getattr(command, name) for name, _, _ in action_layout().parts])
