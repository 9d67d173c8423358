# The crawling posture must be statically stable on its four wheels: with the joints
# held it neither rolls away, nor touches the ground with anything but its wheels.
description: "four-wheel crawling posture under joint position hold stays put for 5 s"
duration_s: 5.0
robot:
  initial:
    mode: hold
    pose: crawl
    torso_height_m: 0.35
expectations:
  - {metric: fell, equals: false}
  - {metric: drift_m, max: 0.01}
  - {metric: body_contacts, max: 0}
  - {metric: static_support_margin_min_m, min: 0.0}
