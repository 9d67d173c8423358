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
  - {metric: com_height_start_m, max: 0.49}
  - {metric: com_height_end_m, min: 0.71}
  - {metric: com_x_max_abs_m, max: 0.005}
  - {metric: vx_max_abs_mps, max: 0.03}
