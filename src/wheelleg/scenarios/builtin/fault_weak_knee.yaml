# Fault injection: the left knee drive gives only 25 % of its 250 N m (62.5 N m) from
# 0.5 s while the balanced robot rises from its squat (Figures 19-20's motion). Holding
# the squat takes 64 N m a knee, and the drives have margin to spare (the knees need at
# most 107 N m, kneeling down): at 50 % the fault would never show. At 25 % the left
# knee saturates for the second at the bottom of the squat, sags, the right knee takes
# up to 81 N m and the torso rolls under a degree; then the rise unloads the knees.
# The robot rides it out. (At 20 % it collapses and the supervisor goes safe:
# tests/test_faults.py.)
description: "balanced squat-to-stand with the left knee drive at 25 % of its torque limit"
duration_s: 9.0
robot:
  initial: {mode: balance, pose: squat, com_height_m: 0.48}
operator:
  timeline:
    - {t_s: 1.5, com_height_m: 0.72}
disturbances:
  faults:
    - {kind: joint_weak, t_s: 0.5, duration_s: 8.5, joint: left_knee, torque_scale: 0.25}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: com_height_end_m, min: 0.71}
