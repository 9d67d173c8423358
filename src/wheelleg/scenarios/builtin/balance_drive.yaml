description: "Experiment 5.1 (Figure 12): accelerate to 1 m/s, cruise, stop, turn in place, then 2 m/s on a straight road"
duration_s: 24.0
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
operator:
  timeline:
    - {t_s: 1.0, v_mps: 1.0, ramp_s: 1.0}
    - {t_s: 5.0, v_mps: 0.0, ramp_s: 1.0}
    - {t_s: 8.0, yaw_rate_radps: 1.0, ramp_s: 0.5}
    - {t_s: 11.0, yaw_rate_radps: 0.0, ramp_s: 0.5}
    - {t_s: 13.0, v_mps: 2.0, ramp_s: 2.0}
    - {t_s: 19.0, v_mps: 0.0, ramp_s: 2.0}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: v_rmse_mps, max: 0.05}
  - {metric: top_speed_mps, min: 2.0}
  - {metric: yaw_rate_rmse_radps, max: 0.1}
