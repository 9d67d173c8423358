"""The compiled drive model (`sim.drives.drive_torques`) against the vectorised numpy
model it replaced, kept here as the oracle: same torques, thermal state, fold-back and
saturation flags to 1e-12 over random commands, joint states, weakened drives, hot
drives and non-finite commands."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.control.types import Command
from wheelleg.robot.joints import INDEX, N_ACTUATED
from wheelleg.robot.params import DEFAULT, DRIVE_FOLDBACK_START
from wheelleg.sim.drives import Drives


class ReferenceDrives:
    """The numpy drive model of `Drives` before it was compiled (same equations)."""

    def __init__(self, torque_scale: float, dt_s: float) -> None:
        joints = DEFAULT.actuated_joints
        self.peak = torque_scale * np.array([j.torque_max_nm for j in joints])
        self.rated = torque_scale * np.array([j.torque_rated_nm for j in joints])
        self.speed_max = np.array([j.speed_max_radps for j in joints])
        self.k = dt_s / np.array([j.thermal_tau_s for j in joints])
        self.elbows = [INDEX[f"{s}_elbow"] for s in DEFAULT.sides]
        self.torque_scale = torque_scale
        self.heat = np.zeros(len(joints))
        self.folded = np.zeros(len(joints), dtype=bool)
        self.was_folded = np.zeros(len(joints), dtype=bool)
        self.fold_changed = False

    def torques(self, cmd: Command, q, dq, scale=None):
        tau = (cmd.q_ref - q) * cmd.kp + (cmd.dq_ref - dq) * cmd.kd + cmd.tau_ff
        nonfinite = not np.isfinite(tau).all()
        tau[~np.isfinite(tau)] = 0.0
        for e in self.elbows:
            r = self.torque_scale * DEFAULT.elbow_curve.rated(float(q[e]))
            self.rated[e] = r
            self.peak[e] = DEFAULT.elbow_curve.peak_over_rated * r
        w = np.clip((self.heat - DRIVE_FOLDBACK_START) / (1.0 - DRIVE_FOLDBACK_START), 0, 1)
        limit = (self.rated - self.peak) * w + self.peak
        if scale is not None:
            limit = limit * scale
        fade = np.maximum(1.0 - np.abs(dq) * (1.0 / self.speed_max), 0.0) * limit
        hi = np.where(dq > 0, fade, limit)
        lo = np.where(dq < 0, -fade, -limit)
        out = np.minimum(np.maximum(tau, lo), hi)
        saturated = out != tau
        x = out / self.rated
        if scale is not None:
            x = np.divide(x, scale, out=x.copy(), where=scale > 0.0)
        self.heat = self.heat + (x * x - self.heat) * self.k
        if self.fold_changed:
            self.was_folded = self.folded.copy()
        self.folded = self.heat > DRIVE_FOLDBACK_START
        self.fold_changed = not np.array_equal(self.folded, self.was_folded)
        return out, saturated, nonfinite


@pytest.mark.parametrize("torque_scale", [1.0, 0.7])
def test_the_compiled_drives_match_the_numpy_model(torque_scale):
    rng = np.random.default_rng(19)
    dt = 0.05  # long cycles: the drives heat past the fold-back and cool within the test
    drives, ref = Drives(DEFAULT, torque_scale, dt), ReferenceDrives(torque_scale, dt)
    folds = nonfinite = saturated = 0
    for k in range(6000):
        hot = (k // 1000) % 2 == 0  # a thousand cycles of large torques, then small ones
        cmd = Command(tau_ff=rng.normal(0.0, 300.0 if hot else 5.0, N_ACTUATED),
                      q_ref=rng.normal(0.0, 1.0, N_ACTUATED),
                      dq_ref=rng.normal(0.0, 5.0, N_ACTUATED),
                      kp=rng.uniform(0.0, 300.0, N_ACTUATED),
                      kd=rng.uniform(0.0, 10.0, N_ACTUATED))
        if k % 97 == 0:
            cmd.tau_ff[rng.integers(N_ACTUATED)] = rng.choice([np.nan, np.inf, -np.inf])
        q = rng.uniform(0.0, 2.8, N_ACTUATED)  # the elbows over their whole curve
        dq = rng.normal(0.0, 15.0, N_ACTUATED)
        scale = rng.uniform(0.0, 1.0, N_ACTUATED) if k % 3 == 0 else None
        if scale is not None:
            scale[rng.integers(N_ACTUATED)] = 0.0  # a dead drive
        out = drives.torques(cmd, q, dq, scale)
        want, want_saturated, want_nonfinite = ref.torques(cmd, q, dq, scale)
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(drives.heat, ref.heat, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(drives.saturated, want_saturated)
        np.testing.assert_array_equal(drives.folded, ref.folded)
        assert drives.fold_changed == ref.fold_changed
        assert drives.nonfinite == want_nonfinite
        folds += drives.fold_changed
        nonfinite += drives.nonfinite
        saturated += drives.saturated.any()
    # The comparison covered fold-backs starting and ending, dropped commands and limits.
    assert folds >= 4 and nonfinite > 50 and saturated > 1000
