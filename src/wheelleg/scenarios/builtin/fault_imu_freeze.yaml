# Fault injection: the IMU freezes (a hung attitude filter: the driver keeps receiving
# the same reading and cannot tell) for 50 ms twice while balancing, at the end of an
# acceleration to 1 m/s and in the braking. The controller balances 50 ms on a stale
# attitude; the robot rides it out. (A 1 s freeze fells it, and the fall is seen only
# when the readings come back: tests/test_faults.py.)
description: "balance through two 50 ms IMU freezes, accelerating to 1 m/s and braking"
duration_s: 8.0
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
operator:
  timeline:
    - {t_s: 1.0, v_mps: 1.0, ramp_s: 1.0}
    - {t_s: 4.5, v_mps: 0.0, ramp_s: 1.0}
disturbances:
  faults:
    - {kind: imu_freeze, t_s: 2.2, duration_s: 0.05}
    - {kind: imu_freeze, t_s: 5.0, duration_s: 0.05}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: v_rmse_mps, max: 0.05}
