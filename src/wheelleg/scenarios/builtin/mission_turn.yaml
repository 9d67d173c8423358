# The mission with a turn, on a map: drive 3 m balanced, turn 90 deg left on the spot,
# drive 1 m, kneel down, change to crawling, then crawl through a 0.50 m x 0.80 m tunnel
# placed in world coordinates, whose 3 m radius curve turns right. The balanced part is
# driven on the operator's speed and yaw rate; the tunnel is followed on the map from
# the robot's own pose estimate, which has counted every metre and every degree since
# the start, through the turn, the kneeling and the transition (`control/pose.py`). The
# tunnel path is refused while balancing (only crawling passes it), with its reason in
# the event log. Judged on ground truth: no contact in the tunnel, and how far the pose
# estimate is from the truth at the end.
description: "drive, turn 90 deg balanced, kneel, kneel to crawl, crawl a curved tunnel placed on the map"
duration_s: 64.0
world:
  tunnels:
    - start: {x_m: 3.1, y_m: 3.8, yaw_deg: 90.0}
      clearance_m: 0.50
      width_m: 0.80
      segments:
        - {straight_m: 1.5}
        - {arc_radius_m: 3.0, angle_deg: -90.0}
        - {straight_m: 1.0}
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
operator:
  timeline:
    - {t_s: 1.0, v_mps: 1.0, ramp_s: 1.0}
    - {t_s: 4.0, v_mps: 0.0, ramp_s: 1.0}
    - {t_s: 6.0, yaw_rate_radps: 0.5, ramp_s: 0.5}
    - {t_s: 9.14, yaw_rate_radps: 0.0, ramp_s: 0.5}
    - {t_s: 10.0, v_mps: 0.5, ramp_s: 1.0}
    - {t_s: 12.0, v_mps: 0.0, ramp_s: 1.0}
    - {t_s: 14.0, request: kneel}
    - {t_s: 23.0, request: kneel_to_crawl}
  path: {follow_tunnel: 0, speed_mps: 0.35}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: passed, equals: true}
  - {metric: tunnel_contacts, max: 0}
  - {metric: impact_vz_mps, min: -0.5, max: 0.5}
  - {metric: kneel_margin_rear_m, min: 0.02}
  - {metric: kneel_margin_front_m, min: 0.02}
  - {metric: static_support_margin_min_m, min: 0.02}
  - {metric: pose_error_final_pct, max: 1.0}
  - {metric: heading_error_final_deg, max: 2.0}
