# Fault injection: while the robot balances and drives at 0.5 m/s, the left knee
# encoder glitches (single-cycle readings 10 deg off, 20 a second, for 3 s), then the
# right hip pitch encoder reads 2 deg off for 3 s (a slipped magnet). The drive's
# position loop and the controller both read the faulty encoder: the glitches are
# torque kicks of one cycle, the offset moves the hip by 2 deg. It rides both out.
description: "balance at 0.5 m/s through knee encoder glitches (10 deg, 20 Hz) and a 2 deg hip encoder offset"
duration_s: 9.0
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
operator:
  timeline:
    - {t_s: 0.5, v_mps: 0.5, ramp_s: 1.0}
disturbances:
  faults:
    - {kind: encoder_spike, t_s: 2.0, duration_s: 3.0, joint: left_knee, offset_deg: 10.0,
       spike_rate_hz: 20.0}
    - {kind: encoder_spike, t_s: 5.5, duration_s: 3.0, joint: right_hip_pitch, offset_deg: 2.0}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: v_rmse_mps, max: 0.05}
