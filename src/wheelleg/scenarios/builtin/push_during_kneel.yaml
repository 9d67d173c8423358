# Experiment 5.3 with a push during the transition: the robot kneels down as in
# kneel.yaml (lowering until 6.5 s, wheels turning back, then the 0.5 s fold from
# 6.75 s), and a 10 N s push from the front (100 N for 0.1 s, high on the torso) meets
# it at 7.0 s, halfway down, against the fall. The fold waits for the fall it slowed,
# and the robot lands on its knee pads. A fall pushed back over the axle is caught by
# the balance controller and kneeling starts again (tests/test_faults.py): the run
# goes on 3 s after the undisturbed landing, time for that second try.
description: "Experiment 5.3 with a 10 N s push from the front halfway through the kneeling fall"
duration_s: 13.0
robot:
  initial: {mode: balance, pose: stand}
operator:
  timeline:
    - {t_s: 0.5, request: kneel}
disturbances:
  pushes:
    - {t_s: 7.0, body: torso, force_n: [-100.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: wrist_wheel_contacts, max: 0}
  - {metric: kneel_margin_rear_m, min: 0.02}
  - {metric: kneel_margin_front_m, min: 0.02}
  - {metric: kneel_com_x_m, min: 0.078}
  - {metric: impact_vz_mps, min: -0.5, max: 0.5}
  - {metric: settle_time_s, max: 2.0}
