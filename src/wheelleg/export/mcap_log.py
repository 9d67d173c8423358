"""A run as an MCAP log that Foxglove reads: JSON messages on channels whose schemas
are Foxglove's own well-known types where one fits (its 3D panel draws them) and the
run's signals otherwise (its Plot panel takes any numeric field).

| topic | schema | what |
|---|---|---|
| `/tf` | foxglove.FrameTransforms | each robot body's frame in `world`, per sample |
| `/robot` | foxglove.SceneUpdate | the robot's shapes, each locked to its body's frame (once) |
| `/world` | foxglove.SceneUpdate | tunnels, boxes, slopes (once) |
| `/com` | foxglove.SceneUpdate | the body CoM as a sphere, per sample |
| `/mode` | wheelleg.Mode | the mode, at the start and at each change |
| `/log` | foxglove.Log | events.jsonl (faults are errors; warnings, refusals, contacts warnings) |
| `/telemetry` | wheelleg.Telemetry | every telemetry signal, per sample (units in the names) |

Log times are the simulated time since the epoch (the run starts at 1970-01-01 00:00).
The schemas are JSON Schemas of the fields written, under Foxglove's type names.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.writer import Writer

from wheelleg.export.run_record import Geom, RunRecord
from wheelleg.robot.rotations import quat_rotate

_NUM = {"type": "number"}
_STR = {"type": "string"}
_INT = {"type": "integer"}


def _obj(**props) -> dict:
    return {"type": "object", "properties": props}


def _list(item: dict) -> dict:
    return {"type": "array", "items": item}


_TIME = _obj(sec=_INT, nsec=_INT)
_VEC3 = _obj(x=_NUM, y=_NUM, z=_NUM)
_QUAT = _obj(x=_NUM, y=_NUM, z=_NUM, w=_NUM)
_POSE = _obj(position=_VEC3, orientation=_QUAT)
_COLOR = _obj(r=_NUM, g=_NUM, b=_NUM, a=_NUM)
_PRIMITIVE = _obj(pose=_POSE, size=_VEC3, color=_COLOR)
_CYLINDER = _obj(pose=_POSE, size=_VEC3, bottom_scale=_NUM, top_scale=_NUM, color=_COLOR)
_ENTITY = _obj(timestamp=_TIME, frame_id=_STR, id=_STR, lifetime=_TIME,
               frame_locked={"type": "boolean"}, cubes=_list(_PRIMITIVE),
               spheres=_list(_PRIMITIVE), cylinders=_list(_CYLINDER))
SCHEMAS = {
    "foxglove.FrameTransforms": _obj(transforms=_list(_obj(
        timestamp=_TIME, parent_frame_id=_STR, child_frame_id=_STR, translation=_VEC3,
        rotation=_QUAT))),
    "foxglove.SceneUpdate": _obj(deletions=_list(_obj()), entities=_list(_ENTITY)),
    "foxglove.Log": _obj(timestamp=_TIME, level=_INT, message=_STR, name=_STR, file=_STR,
                         line=_INT),
    "wheelleg.Mode": _obj(mode=_STR),
}
"""JSON Schemas of the fields this module writes, by schema name."""

WORLD_FRAME = "world"
_LOG_LEVEL = {"fault": 4, "warning": 3, "refused": 3, "contact": 3}
"""foxglove.Log levels (2 info, 3 warning, 4 error) by event kind; others are info."""


def _ns(t_s: float) -> int:
    return round(t_s * 1e9)


def _stamp(t_s: float) -> dict:
    ns = _ns(t_s)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _vec(v) -> dict:
    x, y, z = v
    return {"x": float(x), "y": float(y), "z": float(z)}


def _quat(q_wxyz) -> dict:
    w, x, y, z = q_wxyz
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


def _color(rgba) -> dict:
    r, g, b, a = (float(c) for c in rgba)
    return {"r": r, "g": g, "b": b, "a": a}


def _add_shape(entity: dict, geom: Geom) -> None:
    """Foxglove primitives: sizes are full extents; a capsule is a cylinder with a
    sphere at each end."""
    r, h = geom.size[0], geom.size[1]
    pose = {"position": _vec(geom.pos), "orientation": _quat(geom.quat_wxyz)}
    color = _color(geom.rgba)
    if geom.kind == "box":
        entity["cubes"].append({"pose": pose, "size": _vec(2 * np.asarray(geom.size)),
                                "color": color})
    elif geom.kind == "sphere":
        entity["spheres"].append({"pose": pose, "size": _vec((2 * r,) * 3), "color": color})
    elif geom.kind in ("cylinder", "capsule"):
        entity["cylinders"].append({"pose": pose, "size": _vec((2 * r, 2 * r, 2 * h)),
                                    "bottom_scale": 1.0, "top_scale": 1.0, "color": color})
        if geom.kind == "capsule":
            for end in (-h, h):
                centre = np.asarray(geom.pos) + quat_rotate(geom.quat_wxyz, (0.0, 0.0, end))
                entity["spheres"].append({"pose": {"position": _vec(centre),
                                                   "orientation": pose["orientation"]},
                                          "size": _vec((2 * r,) * 3), "color": color})


def _entity(frame: str, name: str, t_s: float, locked: bool) -> dict:
    return {"timestamp": _stamp(t_s), "frame_id": frame, "id": name,
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": locked, "cubes": [],
            "spheres": [], "cylinders": []}


def _telemetry_schema(record: RunRecord) -> dict:
    return _obj(mode=_STR, **{name: {"type": ["number", "null"]} for name in record.signals})


def write_mcap(record: RunRecord, path: Path) -> None:
    """Write `record` as an MCAP file at `path`."""
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="wheelleg")
        schemas = {**SCHEMAS, "wheelleg.Telemetry": _telemetry_schema(record)}
        ids = {name: writer.register_schema(name=name, encoding="jsonschema",
                                            data=json.dumps(schema).encode())
               for name, schema in schemas.items()}
        topics = {"/tf": "foxglove.FrameTransforms", "/robot": "foxglove.SceneUpdate",
                  "/world": "foxglove.SceneUpdate", "/com": "foxglove.SceneUpdate",
                  "/mode": "wheelleg.Mode", "/log": "foxglove.Log",
                  "/telemetry": "wheelleg.Telemetry"}
        channel = {topic: writer.register_channel(topic=topic, message_encoding="json",
                                                  schema_id=ids[schema])
                   for topic, schema in topics.items()}

        def put(topic: str, t_s: float, message: dict) -> None:
            writer.add_message(channel[topic], log_time=_ns(t_s), publish_time=_ns(t_s),
                               data=json.dumps(message, allow_nan=False).encode())

        t0 = float(record.time_s[0])
        bodies = {body: _entity(body, f"robot/{body}", t0, True) for body in record.bodies}
        world = {"deletions": [], "entities": []}
        for geom in record.geoms:
            if geom.body is not None:
                _add_shape(bodies[geom.body], geom)
            elif geom.kind != "plane":
                entity = _entity(WORLD_FRAME, f"world/{geom.name}", t0, False)
                _add_shape(entity, geom)
                world["entities"].append(entity)
        put("/robot", t0, {"deletions": [], "entities": list(bodies.values())})
        put("/world", t0, world)
        modes = iter(record.modes)
        next_mode = next(modes, None)
        current = record.modes[0][1]
        # Python floats from here: per-element numpy conversions would cost more than
        # the JSON encoding. JSON has no NaN: a signal not defined yet (a tunnel not
        # entered) is null.
        signals = {name: [x if x == x and abs(x) != float("inf") else None
                          for x in values.tolist()] for name, values in record.signals.items()}
        positions, attitudes = record.body_pos.tolist(), record.body_quat_wxyz.tolist()
        coms = record.com.tolist()
        for i, t in enumerate(record.time_s.tolist()):
            while next_mode is not None and next_mode[0] <= t:
                put("/mode", next_mode[0], {"mode": next_mode[1]})
                current = next_mode[1]
                next_mode = next(modes, None)
            stamp = _stamp(t)
            put("/tf", t, {"transforms": [
                {"timestamp": stamp, "parent_frame_id": WORLD_FRAME, "child_frame_id": b,
                 "translation": _vec(positions[i][k]), "rotation": _quat(attitudes[i][k])}
                for k, b in enumerate(record.bodies)]})
            com = _entity(WORLD_FRAME, "com", t, False)
            com["spheres"].append({"pose": {"position": _vec(coms[i]),
                                            "orientation": _quat((1.0, 0.0, 0.0, 0.0))},
                                   "size": _vec((0.06,) * 3),
                                   "color": _color((0.9, 0.15, 0.15, 1.0))})
            put("/com", t, {"deletions": [], "entities": [com]})
            put("/telemetry", t, {"mode": current,
                                  **{name: values[i] for name, values in signals.items()}})
        for e in record.events:
            t = float(e.get("t_s", 0.0))
            put("/log", t, {"timestamp": _stamp(t), "level": _LOG_LEVEL.get(e.get("kind"), 2),
                            "message": str(e.get("message", "")), "name": str(e.get("kind", "")),
                            "file": "events.jsonl", "line": 0})
        writer.finish()
