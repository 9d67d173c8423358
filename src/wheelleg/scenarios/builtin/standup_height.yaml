# Judged on the true CoM height. The balance controller places the CoM by its model; a
# campaign's robot with other link lengths and torso CoM would stand off by that model
# error, which the CoM height identifier (control/com_height.py) learns from the ankle
# force sensors while the robot sways (3 mrad at 3.5 Hz) and the stance then makes up.
# The operator asks for the squat's height from the start, so that the robot learns it
# while it settles; it holds the final height 6 s, long enough for the identifier to
# settle again.
description: "Figures 19-20: balanced, settled for 3 s, the CoM rises from 0.48 m to 0.72 m above the wheel axis"
duration_s: 13.0
robot:
  initial: {mode: balance, pose: squat, com_height_m: 0.48}
operator:
  timeline:
    - {t_s: 0.0, com_height_m: 0.48}
    - {t_s: 3.0, com_height_m: 0.72}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: com_height_start_m, min: 0.47, max: 0.49}
  - {metric: com_height_end_m, min: 0.71, max: 0.73}
  - {metric: com_x_max_abs_m, max: 0.005}
  - {metric: vx_max_abs_mps, max: 0.03}
