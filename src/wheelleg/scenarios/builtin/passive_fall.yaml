# Sanity check of the simulation: with every motor off, the robot cannot stay up.
description: "the robot placed upright with zero torques falls"
duration_s: 3.0
robot:
  initial:
    mode: passive
    pose: stand
    pitch_deg: 2.0   # a small forward tilt, so that it falls the same way every run
expectations:
  - {metric: fell, equals: true}
