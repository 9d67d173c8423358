# The mission: the paper's whole mode cycle as one run, there and back to balancing.
# The robot drives 3 m balanced on two wheels, kneels down (Section 4.1), changes to
# crawling by the motion library (4.2.2), crawls through a 0.45 m high passage with a
# 30 deg left curve of 2.5 m radius on its own pose estimate, kneels again, stands back up
# (4.2: the lean until the knees leave the ground, the QP (30)-(31) to the mechanical
# median, the hand-over to balance), rises to full height and drives away.
#
# The crawl's path is given as waypoints: the passage's centreline, run on 3 m past the
# exit, so that the robot kneels and swings its torso back clear of the ceiling. It is
# followed from the robot's one pose estimate, counted from the start through every
# mode (`control/pose.py`), and refused while balancing (it enters the passage).
description: "The round trip: drive 3 m balanced, kneel, crawl a 0.45 m passage with a curve, kneel, stand up, drive away at full height"
duration_s: 80.0
world:
  tunnels:
    - start: {x_m: 5.3, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.45
      width_m: 0.8
      segments:
        - {straight_m: 1.0}
        - {arc_radius_m: 2.5, angle_deg: 30.0}
        - {straight_m: 1.0}
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
operator:
  path:
    waypoints_m: [[4.3, 0.0], [6.3, 0.0], [6.734, 0.038], [7.155, 0.151], [7.55, 0.335],
                  [8.416, 0.835], [11.014, 2.335]]
    speed_mps: 0.35
  timeline:
    - {t_s: 1.0, v_mps: 1.0, ramp_s: 1.0}
    - {t_s: 4.0, v_mps: 0.0, ramp_s: 1.0}
    - {t_s: 8.0, request: kneel}
    - {t_s: 19.0, request: kneel_to_crawl}
    - {t_s: 29.0, torso_height_m: 0.33}
    - {t_s: 52.0, request: stand}
    - {t_s: 73.0, v_mps: 0.5, ramp_s: 1.0}
    - {t_s: 77.0, v_mps: 0.0, ramp_s: 1.0}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: top_speed_mps, min: 0.9, name: "balanced drive at 1 m/s"}
  - {metric: impact_vz_mps, min: -0.5, max: 0.5}
  - {metric: kneel_com_x_m, min: 0.078}
  - {metric: kneel_margin_rear_m, min: 0.02}
  - {metric: kneel_margin_front_m, min: 0.02}
  - {metric: static_support_margin_min_m, min: 0.02}
  - {metric: passed, equals: true}
  - {metric: tunnel_contacts, max: 0}
  - {metric: handoff_com_x_m, min: -0.005, max: 0.005}
  - {metric: handoff_vx_mps, min: -0.03, max: 0.03}
  - {metric: knee_recontacts, max: 0}
  - {metric: standup_failures, max: 0}
  - {metric: com_height_end_m, min: 0.71, max: 0.73}
  - {metric: distance_after_standup_m, min: 1.9}
  - {metric: final_mode, equals: balance}
