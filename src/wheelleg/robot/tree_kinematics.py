"""The fixed kinematic tree's forward kinematics as one compiled kernel (numba).

What `wheelleg.robot.dynamics.Dynamics.update` asks of Pinocchio every control cycle --
the joint frames' placements and velocities, the whole robot's CoM and its velocity --
for this tree only: a free-flyer torso carrying revolute joints. The tree is read off
the Pinocchio model once (parents, placements, axes, inertias), so the two cannot
describe different robots; tests hold the kernel to Pinocchio to 1e-12. Pinocchio stays the dynamics
library: it is the reference, and it computes everything not on the per-cycle path.

The kernels that call each other live in this one module: numba's cache is
invalidated by a change of the calling function's file only, so a caller in another
module would keep machine code compiled against an older callee.
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin

FRAME_COLUMNS = 18
"""Per joint in the kernel's output: world rotation (9, by rows), origin (3) [m], angular
velocity (3) [rad/s] and origin velocity (3) [m/s], world axes."""


class TreeArrays:
    """The constants the kernel reads, from a Pinocchio model of a free-flyer root
    (joint 1) and revolute joints after it, each joint after its parent. Packed into two
    arrays: a compiled function's call costs about half a microsecond per argument."""

    def __init__(self, model: pin.Model) -> None:
        n = model.njoints
        if model.joints[1].shortname() != "JointModelFreeFlyer" or any(
                model.joints[i].nq != 1 or model.joints[i].nv != 1 for i in range(2, n)):
            raise ValueError("tree kinematics: a free-flyer root and revolute joints only")
        self.n = n
        self.index = np.array((model.parents, model.idx_qs, model.idx_vs), dtype=np.int64)
        """(3, n): each joint's parent (0: the universe), first entry in the configuration
        vector and in the velocity vector."""
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        self.body = np.zeros((n, 28))
        """(n, 28): each joint's placement in its parent's frame, rotation (9, by rows)
        and translation (3) [m]; its axis in its own frame (3, unit; zero for the root);
        the mass it carries [kg], that mass's CoM in its frame (3) [m] and its
        rotational inertia about that CoM in its frame (9, by rows) [kg m^2]."""
        for i in range(n):
            placement, inertia = model.jointPlacements[i], model.inertias[i]
            row = self.body[i]
            row[:9] = placement.rotation.ravel()
            row[9:12] = placement.translation
            if i >= 2:
                J = pin.getJointJacobian(model, data, i, pin.ReferenceFrame.LOCAL)
                row[12:15] = J[3:, model.idx_vs[i]]
            row[15] = inertia.mass
            row[16:19] = inertia.lever
            row[19:28] = inertia.inertia.ravel()

    def frames(self) -> np.ndarray:
        """An output array for the kernel: (n + 1, `FRAME_COLUMNS`), the last row the
        tree's CoM (3) [m] and its velocity (3) [m/s]."""
        return np.zeros((self.n + 1, FRAME_COLUMNS))


@numba.njit(cache=True)
def tree_kinematics(q: np.ndarray, v: np.ndarray, index: np.ndarray, body: np.ndarray,
                    frames: np.ndarray) -> None:
    """Forward kinematics of configuration `q` and velocity `v` (Pinocchio's layout: the
    root's position, quaternion (x, y, z, w), joint angles; its linear and angular
    velocity in its own frame, joint rates) of the tree `index`, `body` (`TreeArrays`)
    into `frames` (`TreeArrays.frames`). `NUMBA_DISABLE_JIT=1` runs it as Python."""
    n = index.shape[1]
    parent, q_index, v_index = index[0], index[1], index[2]
    F = frames  # F[i, 3 a + b]: R_i[a, b]; F[i, 9:12] origin, 12:15 omega, 15:18 velocity
    F[:, :] = 0.0
    F[0, 0] = F[0, 4] = F[0, 8] = 1.0
    # The root: the quaternion's rotation (as Eigen's, for a unit quaternion) and its
    # placement in the universe.
    k = q_index[1]
    x, y, z, s = q[k + 3], q[k + 4], q[k + 5], q[k + 6]
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    Q = np.empty((3, 3))
    Q[0, 0], Q[0, 1], Q[0, 2] = 1.0 - (ty * y + tz * z), tx * y - tz * s, tx * z + ty * s
    Q[1, 0], Q[1, 1], Q[1, 2] = tx * y + tz * s, 1.0 - (tx * x + tz * z), ty * z - tx * s
    Q[2, 0], Q[2, 1], Q[2, 2] = tx * z - ty * s, ty * z + tx * s, 1.0 - (tx * x + ty * y)
    r = v_index[1]
    for a in range(3):
        F[1, 9 + a] = body[1, 9 + a]
        for b in range(3):
            F[1, 9 + a] += body[1, 3 * a + b] * q[k + b]
            acc = 0.0
            for c in range(3):
                acc += body[1, 3 * a + c] * Q[c, b]
            F[1, 3 * a + b] = acc
    for a in range(3):
        for b in range(3):
            F[1, 15 + a] += F[1, 3 * a + b] * v[r + b]
            F[1, 12 + a] += F[1, 3 * a + b] * v[r + 3 + b]
    # The revolute joints, parents first: R_i = R_p R_placement Rot(axis, q_i).
    for i in range(2, n):
        j = parent[i]
        qi, dqi = q[q_index[i]], v[v_index[i]]
        ux, uy, uz = body[i, 12], body[i, 13], body[i, 14]
        c, s = np.cos(qi), np.sin(qi)
        t = 1.0 - c
        Q[0, 0], Q[0, 1], Q[0, 2] = c + t * ux * ux, t * ux * uy - s * uz, t * ux * uz + s * uy
        Q[1, 0], Q[1, 1], Q[1, 2] = t * ux * uy + s * uz, c + t * uy * uy, t * uy * uz - s * ux
        Q[2, 0], Q[2, 1], Q[2, 2] = t * ux * uz - s * uy, t * uy * uz + s * ux, c + t * uz * uz
        for a in range(3):
            acc = 0.0
            for b in range(3):
                acc += F[j, 3 * a + b] * body[i, 9 + b]
            F[i, 9 + a] = F[j, 9 + a] + acc
        for a in range(3):
            r0 = r1 = r2 = 0.0  # row a of R_p R_placement, turned by the joint after
            for c2 in range(3):
                f = F[j, 3 * a + c2]
                r0 += f * body[i, 3 * c2]
                r1 += f * body[i, 3 * c2 + 1]
                r2 += f * body[i, 3 * c2 + 2]
            F[i, 3 * a] = r0 * Q[0, 0] + r1 * Q[1, 0] + r2 * Q[2, 0]
            F[i, 3 * a + 1] = r0 * Q[0, 1] + r1 * Q[1, 1] + r2 * Q[2, 1]
            F[i, 3 * a + 2] = r0 * Q[0, 2] + r1 * Q[1, 2] + r2 * Q[2, 2]
        # The origin moves with the parent's rigid motion; the joint turns about it.
        dx, dy, dz = F[i, 9] - F[j, 9], F[i, 10] - F[j, 10], F[i, 11] - F[j, 11]
        wx, wy, wz = F[j, 12], F[j, 13], F[j, 14]
        F[i, 15] = F[j, 15] + wy * dz - wz * dy
        F[i, 16] = F[j, 16] + wz * dx - wx * dz
        F[i, 17] = F[j, 17] + wx * dy - wy * dx
        for a in range(3):
            F[i, 12 + a] = F[j, 12 + a] + (F[i, 3 * a] * ux + F[i, 3 * a + 1] * uy
                                           + F[i, 3 * a + 2] * uz) * dqi
    # The CoM and its velocity: each joint's mass at its lever, moving rigidly with it.
    total = 0.0
    for i in range(n):
        m = body[i, 15]
        if m == 0.0:
            continue
        total += m
        lx, ly, lz = body[i, 16], body[i, 17], body[i, 18]
        cx = F[i, 0] * lx + F[i, 1] * ly + F[i, 2] * lz
        cy = F[i, 3] * lx + F[i, 4] * ly + F[i, 5] * lz
        cz = F[i, 6] * lx + F[i, 7] * ly + F[i, 8] * lz
        wx, wy, wz = F[i, 12], F[i, 13], F[i, 14]
        F[n, 0] += m * (F[i, 9] + cx)
        F[n, 1] += m * (F[i, 10] + cy)
        F[n, 2] += m * (F[i, 11] + cz)
        F[n, 3] += m * (F[i, 15] + wy * cz - wz * cy)
        F[n, 4] += m * (F[i, 16] + wz * cx - wx * cz)
        F[n, 5] += m * (F[i, 17] + wx * cy - wy * cx)
    for a in range(6):
        F[n, a] /= total


@numba.njit(cache=True)
def composite_inertia(body: np.ndarray, frames: np.ndarray, excluded: np.ndarray,
                      out: np.ndarray) -> None:
    """Mass properties of the tree less the `excluded` joints' own bodies, placed as in
    `frames` (`tree_kinematics`'s output, world frame): into `out` (13,) the mass [kg],
    the CoM (3) [m] and the rotational inertia about it (9, by rows, world axes)
    [kg m^2]: the sum of each body's R I R^T and its parallel-axis term."""
    n = body.shape[0]
    # Each body counted, and its CoM in the world, once for both passes.
    keep = np.empty(n, dtype=np.bool_)
    p = np.empty((n, 3))
    m_total = cx = cy = cz = 0.0
    for i in range(n):
        m = body[i, 15]
        skip = m == 0.0
        for e in excluded:
            skip = skip or e == i
        keep[i] = not skip
        if skip:
            continue
        lx, ly, lz = body[i, 16], body[i, 17], body[i, 18]
        for a in range(3):
            p[i, a] = (frames[i, 9 + a] + frames[i, 3 * a] * lx + frames[i, 3 * a + 1] * ly
                       + frames[i, 3 * a + 2] * lz)
        m_total += m
        cx += m * p[i, 0]
        cy += m * p[i, 1]
        cz += m * p[i, 2]
    cx, cy, cz = cx / m_total, cy / m_total, cz / m_total
    out[:] = 0.0
    out[0], out[1], out[2], out[3] = m_total, cx, cy, cz
    RI = np.empty((3, 3))
    d = np.empty(3)
    for i in range(n):
        if not keep[i]:
            continue
        m = body[i, 15]
        d[0], d[1], d[2] = p[i, 0] - cx, p[i, 1] - cy, p[i, 2] - cz
        dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        for a in range(3):  # R I
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    acc += frames[i, 3 * a + c] * body[i, 19 + 3 * c + b]
                RI[a, b] = acc
        for a in range(3):  # R I R^T + m (|d|^2 1 - d d^T)
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    acc += RI[a, c] * frames[i, 3 * b + c]
                out[4 + 3 * a + b] += acc + m * ((dd if a == b else 0.0) - d[a] * d[b])


@numba.njit(cache=True)
def gravity_and_contacts(index: np.ndarray, body: np.ndarray, frames: np.ndarray,
                         gravity: np.ndarray, feet: np.ndarray, g_out: np.ndarray,
                         Jz_out: np.ndarray) -> None:
    """At the placements `frames` (`tree_kinematics`): the generalized gravity `g_out`
    (nv,), the torques and base wrench that hold the tree still against `gravity` (3,)
    [m/s^2] (Pinocchio's `computeGeneralizedGravity`: the base's force and moment in its
    own frame, then each joint's torque [N, N m]), and the z rows `Jz_out` (n_feet, nv)
    of the `feet` joints' origin velocity Jacobians in world axes (Pinocchio's
    LOCAL_WORLD_ALIGNED): d v_z / d v."""
    n = index.shape[1]
    parent, v_index = index[0], index[2]
    F = frames
    # Each subtree's mass and first moment sum m c (world) [kg, kg m], leaves first.
    sub = np.zeros((n, 4))
    for i in range(n - 1, 0, -1):
        m = body[i, 15]
        lx, ly, lz = body[i, 16], body[i, 17], body[i, 18]
        sub[i, 0] += m
        for a in range(3):
            sub[i, 1 + a] += m * (F[i, 9 + a] + F[i, 3 * a] * lx + F[i, 3 * a + 1] * ly
                                  + F[i, 3 * a + 2] * lz)
        if parent[i] > 0:
            for a in range(4):
                sub[parent[i], a] += sub[i, a]
    gx, gy, gz = -gravity[0], -gravity[1], -gravity[2]  # the holding force per kg
    for i in range(1, n):
        M = sub[i, 0]
        # The subtree's holding force M (-g) and its moment about the joint's origin.
        dx = sub[i, 1] - M * F[i, 9]
        dy = sub[i, 2] - M * F[i, 10]
        dz = sub[i, 3] - M * F[i, 11]
        nx, ny, nz = dy * gz - dz * gy, dz * gx - dx * gz, dx * gy - dy * gx
        k = v_index[i]
        if i == 1:  # the free-flyer: force and moment in its own frame, R^T
            for a in range(3):
                g_out[k + a] = M * (F[1, a] * gx + F[1, 3 + a] * gy + F[1, 6 + a] * gz)
                g_out[k + 3 + a] = F[1, a] * nx + F[1, 3 + a] * ny + F[1, 6 + a] * nz
        else:  # a revolute joint: the moment about its world axis R_i u_i
            ux, uy, uz = body[i, 12], body[i, 13], body[i, 14]
            ax = F[i, 0] * ux + F[i, 1] * uy + F[i, 2] * uz
            ay = F[i, 3] * ux + F[i, 4] * uy + F[i, 5] * uz
            az = F[i, 6] * ux + F[i, 7] * uy + F[i, 8] * uz
            g_out[k] = ax * nx + ay * ny + az * nz
    Jz_out[:, :] = 0.0
    for row in range(feet.size):
        f = feet[row]
        px, py = F[f, 9], F[f, 10]
        j = f
        while j > 0:
            k = v_index[j]
            dx, dy = px - F[j, 9], py - F[j, 10]
            if j == 1:  # the base's linear, then angular velocity, both in its frame
                for a in range(3):
                    Jz_out[row, k + a] = F[1, 6 + a]
                    Jz_out[row, k + 3 + a] = F[1, a] * dy - F[1, 3 + a] * dx
            else:  # (R_j u_j) x (p_f - p_j), its z
                ux, uy, uz = body[j, 12], body[j, 13], body[j, 14]
                ax = F[j, 0] * ux + F[j, 1] * uy + F[j, 2] * uz
                ay = F[j, 3] * ux + F[j, 4] * uy + F[j, 5] * uz
                Jz_out[row, k] = ax * dy - ay * dx
            j = parent[j]


@numba.njit(cache=True)
def wheel_frame_state(quat_wxyz: np.ndarray, q_act: np.ndarray, gyro_radps: np.ndarray,
                      dq_act: np.ndarray, q: np.ndarray, v: np.ndarray, index: np.ndarray,
                      body: np.ndarray, frames: np.ndarray, select: np.ndarray,
                      out: np.ndarray) -> None:
    """`wheelleg.robot.dynamics.Dynamics.update`'s cycle: the state into Pinocchio's
    `q`, `v` (torso at the origin, at rest but for its rotation), the tree's kinematics
    into `frames` (`tree_kinematics`), and from them into `out[:16]`: the body CoM in Sigma_w [m]
    (5)/(23) and its velocity relative to the axle [m/s], the axle midpoint in the
    world frame [m], Sigma_w's heading (cos, sin), the axle's velocity relative to the
    torso, world axes [m/s], and the two wheels' spins about their own y [rad/s].
    `select`: the two wheels' joints, the actuated joints' entries in `q`, then in `v`;
    `out[16:]`: the robot's, one wheel's and the body's mass [kg]."""
    na = (select.size - 2) // 2
    if q_act.size != na or dq_act.size != na or gyro_radps.size != 3 or quat_wxyz.size != 4:
        raise ValueError("Dynamics.update: an attitude (4,), joint angles and rates "
                         "(one per actuated joint) and a torso rate (3,)")
    q[3], q[4], q[5], q[6] = quat_wxyz[1], quat_wxyz[2], quat_wxyz[3], quat_wxyz[0]
    for k in range(na):
        q[select[2 + k]] = q_act[k]
        v[select[2 + na + k]] = dq_act[k]
    v[3], v[4], v[5] = gyro_radps[0], gyro_radps[1], gyro_radps[2]
    tree_kinematics(q, v, index, body, frames)
    jL, jR, n = select[0], select[1], index.shape[1]
    M, mw, Mb = out[16], out[17], out[18]
    L, Rt = frames[jL], frames[jR]
    ox, oy, oz = 0.5 * (L[9] + Rt[9]), 0.5 * (L[10] + Rt[10]), 0.5 * (L[11] + Rt[11])
    ax, ay = L[9] - Rt[9], L[10] - Rt[10]
    norm = (ax * ax + ay * ay) ** 0.5
    cy, sy = ay / norm, -ax / norm
    # Body CoM relative to the axle midpoint, world axes, then turned into Sigma_w.
    com = frames[n]
    px = (M * com[0] - 2 * mw * ox) / Mb - ox
    py = (M * com[1] - 2 * mw * oy) / Mb - oy
    pz = (M * com[2] - 2 * mw * oz) / Mb - oz
    out[0], out[1], out[2] = cy * px + sy * py, cy * py - sy * px, pz
    vx, vy, vz = L[15] + Rt[15], L[16] + Rt[16], L[17] + Rt[17]
    ux = (M * com[3] - mw * vx) / Mb - 0.5 * vx
    uy = (M * com[4] - mw * vy) / Mb - 0.5 * vy
    uz = (M * com[5] - mw * vz) / Mb - 0.5 * vz
    out[3], out[4], out[5] = cy * ux + sy * uy, cy * uy - sy * ux, uz
    out[6], out[7], out[8], out[9], out[10] = ox, oy, oz, cy, sy
    out[11], out[12], out[13] = 0.5 * vx, 0.5 * vy, 0.5 * vz
    # Each wheel's angular velocity in its own frame, R^T omega; its y.
    out[14] = L[1] * L[12] + L[4] * L[13] + L[7] * L[14]
    out[15] = Rt[1] * Rt[12] + Rt[4] * Rt[13] + Rt[7] * Rt[14]
