"""Ground truth of a simulated run, for evaluation only: the door `eval/` reads the
simulator through, so that it never touches a physics engine itself.

A backend's `Truth` copies, once a control cycle, what evaluation needs of the true state
into a chunk of rows (`capture`, a plain copy: this runs in the 1 kHz loop), and derives
the named telemetry columns from a chunk at once (`columns`): the robot's CoM relative to
the wheel axle, its attitude and speeds, its joints and the torques applied, foot
positions, contacts, the knee pads' force, how far it reaches into the tunnels; and, for
a consumer that needs it every cycle, the state now (`now`). `params`
are the true robot's parameters (the nominal ones with the scenario's perturbation).
The MuJoCo backend's is `sim.mujoco_truth.MujocoTruth`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import replace

import numpy as np

from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.scenarios.schema import Scenario

CHUNK_ROWS = 1000
"""Rows per chunk: one second of the 1 kHz loop."""


def true_params(scenario: Scenario, nominal: RobotParams = DEFAULT) -> RobotParams:
    """The simulated robot: the nominal one with the scenario's perturbation."""
    p = scenario.robot.perturbation
    g = nominal.geometry
    s = p.link_length_scale
    geometry = replace(g, thigh=g.thigh * s, calf=g.calf * s, upper_arm=g.upper_arm * s,
                       forearm=g.forearm * s)
    m = nominal.masses
    masses = replace(m, **{f: getattr(m, f) * p.mass_scale for f in (
        "body_kg", "wheel_kg", "wheel_axle_inertia_kgm2", "hip_kg", "thigh_kg", "calf_kg",
        "shoulder_kg", "upper_arm_kg", "forearm_kg", "wrist_wheel_kg")})
    c = nominal.contact
    f = p.friction_scale
    contact = replace(c, **{k: (getattr(c, k)[0] * f, *getattr(c, k)[1:]) for k in (
        "wheel_friction", "pad_friction", "body_friction")})
    return replace(nominal, geometry=geometry, masses=masses, contact=contact)


class Truth(ABC):
    """What evaluation reads of a simulated robot, a chunk of cycles at a time."""

    params: RobotParams
    """The true robot."""

    @abstractmethod
    def capture(self, row: int) -> None:
        """Copy this cycle's true state into row `row` (< `CHUNK_ROWS`) of the chunk."""

    @abstractmethod
    def columns(self, n: int) -> dict[str, np.ndarray]:
        """The named columns of the chunk's first `n` rows, (n,) each; rates continue
        from the previous chunk's last row."""

    def now(self) -> dict[str, float]:
        """The state now, for a consumer that needs it every cycle (the Gymnasium
        environment's reward and termination): `time_s` and the columns of the robot's
        attitude, base, axle, body CoM, speeds and contacts (not the feet, joints,
        torques, knee force or tunnel probes) for the current cycle, its rates from the
        previous call (zero at the first). Call it once a control cycle; it is
        independent of `capture` and `columns`."""
        raise NotImplementedError(f"{type(self).__name__} has no per-cycle state")
