# Experiment 5.4, second part (Figures 9, 17, 18): from kneeling on the drive wheels and
# knee pads back to balanced standing. On the request the upper body winds up and swings
# back along a planned CoM trajectory, mapped to the hips through the CoM Jacobian (29),
# until the knees leave the ground (stage one); then every cycle the QP (30)-(31) on the
# underactuated model (28) brings the CoM over the axle at rest in the lowest balanced
# stance (stage two), and the balance mode takes over and raises the CoM to 0.72 m,
# which it then holds for 5 s (control/standup.py).
description: "Experiment 5.4: kneeling to balanced standing at full height, then 5 s of balance"
duration_s: 16.0
robot:
  initial: {mode: kneel}
operator:
  timeline:
    - {t_s: 0.5, request: stand}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: final_mode, equals: balance}
  - {metric: handoff_com_x_m, min: -0.005, max: 0.005}
  - {metric: handoff_vx_mps, min: -0.03, max: 0.03}
  - {metric: knee_recontacts, max: 0}
  - {metric: com_height_end_m, min: 0.71, max: 0.73}
