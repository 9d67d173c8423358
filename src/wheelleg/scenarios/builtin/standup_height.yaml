# The heights judged are the nominal model's at the true posture (`com_height_model_*`),
# as the real robot measures the CoM height it plots in Figure 20: a campaign's robot
# with other masses and lengths stands where its model says, off by that model error,
# which `com_height_end_m` (the true height) reports and no CoM-blind controller could
# remove.
description: "Figures 19-20: balanced, settled for 3 s, the CoM rises from 0.48 m to 0.72 m above the wheel axis"
duration_s: 10.5
robot:
  initial: {mode: balance, pose: squat, com_height_m: 0.48}
operator:
  timeline:
    - {t_s: 3.0, com_height_m: 0.72}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: com_height_model_start_m, max: 0.49}
  - {metric: com_height_model_end_m, min: 0.71}
  - {metric: com_x_max_abs_m, max: 0.005}
  - {metric: vx_max_abs_mps, max: 0.03}
