# Experiment 5.3 (Figures 14-15): from balanced standing to kneeling on the drive wheels
# and the knee pads. On the request the balance controller lowers the CoM to 0.36 m
# (6 s at its 0.06 m/s), the wheels turn back by 0.15 rad so that the robot tips
# forward, stop, and the joints fold into the optimal kneeling posture of (27) during
# the fall (control/kneel.py). The paper reports P_CoM_x > 0.078 m once kneeling.
# The run goes on 4.7 s after the undisturbed landing (7.3 s): time for a second try
# after a fall given back to balance (its 1 s wait, the tip and the fold) and its 2 s
# to settle, as in push_during_kneel.yaml.
description: "Experiment 5.3: balanced standing to kneeling on wheels and knee pads, CoM in the stable region"
duration_s: 12.0
robot:
  initial: {mode: balance, pose: stand}
operator:
  timeline:
    - {t_s: 0.5, request: kneel}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: wrist_wheel_contacts, max: 0}
  - {metric: kneel_margin_rear_m, min: 0.02}
  - {metric: kneel_margin_front_m, min: 0.02}
  - {metric: kneel_com_x_m, min: 0.078}
  - {metric: impact_vz_mps, min: -0.5, max: 0.5}
  - {metric: settle_time_s, max: 2.0}
  - {metric: knee_impact_force_peak_bw, max: 2.5}
