# `wheelleg teleop`'s default world: the mission's 0.45 m passage 5 m ahead on flat
# ground, the robot standing balanced; the keyboard drives (no timeline). Run without
# the viewer (`wheelleg run teleop`), it balances in place for the duration.
description: "drive by keyboard (wheelleg teleop): flat ground and the mission's 0.45 m passage 5 m ahead"
duration_s: 600.0
world:
  tunnels:
    - start: {x_m: 5.0, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.45
      width_m: 0.8
      segments: [{straight_m: 2.5}]
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
