"""A run as a Rerun recording (.rrd): the robot's bodies moving in 3D with the CoM
and the world's fixed geometry, the mode and the events as text logs, and every
telemetry signal as a time series, all on one `sim_time` timeline.

Entities: `world/robot/<body>` (a transform per sample, its shapes static under it),
`world/com`, `world/<geom>` for tunnels and boxes, `log/mode`, `log/events`,
`signals/<telemetry column>`. Open it with `rerun FILE.rrd` (the viewer ships with the
`rerun-sdk` package).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from wheelleg.export.run_record import Geom, RunRecord
from wheelleg.robot.rotations import quat_rotate, xyzw

TIMELINE = "sim_time"
"""The one timeline: simulated time."""

_LEVELS = {"fault": rr.TextLogLevel.ERROR, "warning": rr.TextLogLevel.WARN,
           "refused": rr.TextLogLevel.WARN, "contact": rr.TextLogLevel.WARN}
"""Event kinds above INFO."""


def shape(geom: Geom):
    """The Rerun archetype drawing `geom` in its body's frame (None for a plane)."""
    rgb = [int(255 * c) for c in geom.rgba]
    r, h = geom.size[0], geom.size[1]
    quat = rr.Quaternion(xyzw=xyzw(geom.quat_wxyz))
    if geom.kind == "box":
        return rr.Boxes3D(half_sizes=[geom.size], centers=[geom.pos], quaternions=[quat],
                          colors=[rgb], fill_mode="solid")
    if geom.kind == "sphere":
        return rr.Ellipsoids3D(half_sizes=[(r, r, r)], centers=[geom.pos], colors=[rgb],
                               fill_mode="solid")
    if geom.kind == "cylinder":
        return rr.Cylinders3D(lengths=[2 * h], radii=[r], centers=[geom.pos],
                              quaternions=[quat], colors=[rgb], fill_mode="solid")
    if geom.kind == "capsule":
        # Rerun's capsule starts at its translation and runs along +z.
        start = np.asarray(geom.pos) - quat_rotate(geom.quat_wxyz, (0.0, 0.0, h))
        return rr.Capsules3D(lengths=[2 * h], radii=[r], translations=[start],
                             quaternions=[quat], colors=[rgb], fill_mode="solid")
    return None


def _blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="world", name="robot"),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="signals", name="balance", contents=[
                "signals/v_cmd_mps", "signals/v_mps", "signals/theta_rad",
                "signals/com_height_m"]),
            rrb.TextLogView(origin="log", name="modes and events"),
        ),
        column_shares=[3, 2],
    ))


def write_rrd(record: RunRecord, path: Path) -> None:
    """Write `record` as a Rerun recording at `path`."""
    rec = rr.RecordingStream("wheelleg", recording_id=f"{record.scenario}")
    rec.save(path, default_blueprint=_blueprint())
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    times = [rr.TimeColumn(TIMELINE, duration=record.time_s)]
    for k, body in enumerate(record.bodies):
        rec.send_columns(f"world/robot/{body}", indexes=times,
                         columns=rr.Transform3D.columns(
                             translation=record.body_pos[:, k],
                             quaternion=xyzw(record.body_quat_wxyz[:, k])))
    for geom in record.geoms:
        drawn = shape(geom)
        if drawn is None:
            continue
        where = f"world/robot/{geom.body}" if geom.body else "world"
        rec.log(f"{where}/{geom.name}", drawn, static=True)
    rec.send_columns("world/com", indexes=times,
                     columns=rr.Points3D.columns(positions=record.com))
    rec.log("world/com", rr.Points3D.from_fields(radii=0.03, colors=[(230, 40, 40)]),
            static=True)
    for name, values in record.signals.items():
        rec.send_columns(f"signals/{name}", indexes=times,
                         columns=rr.Scalars.columns(scalars=values))
    t_modes = np.array([t for t, _ in record.modes])
    rec.send_columns("log/mode", indexes=[rr.TimeColumn(TIMELINE, duration=t_modes)],
                     columns=rr.TextLog.columns(text=[m for _, m in record.modes]))
    for e in record.events:
        rec.set_time(TIMELINE, duration=float(e.get("t_s", 0.0)))
        rec.log("log/events", rr.TextLog(f"{e.get('kind', '')}: {e.get('message', '')}",
                                         level=_LEVELS.get(e.get("kind"),
                                                           rr.TextLogLevel.INFO)))
    rec.flush()
    rec.disconnect()
