# The mission's round trip (`mission`) with no mode requests: the operator only says
# "drive on at 1 m/s" and gives the passage's centreline for crawling. The autonomy sees
# the 0.45 m passage with the head rangefinder, slows, kneels, changes to crawling, sets
# the torso height for the underside it measures and crawls through the curve; once the
# ceiling is high again behind and ahead of it, it kneels, stands up (the table's way:
# crawl_to_kneel, stand) and drives away balanced at full height.
description: "autonomy: the mission's round trip with no mode requests (kneel, crawl the curved 0.45 m passage, stand up and drive away by itself)"
duration_s: 90.0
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
sensors:
  rangefinders:
    - {part: urg_04lx}
operator:
  path:
    waypoints_m: [[4.3, 0.0], [6.3, 0.0], [6.734, 0.038], [7.155, 0.151], [7.55, 0.335],
                  [8.416, 0.835], [11.014, 2.335]]
    speed_mps: 0.35
  timeline:
    - {t_s: 1.0, v_mps: 1.0, ramp_s: 1.0}
autonomy: {enabled: true}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: passed, equals: true}
  - {metric: tunnel_contacts, max: 0}
  - {metric: ready_before_mouth_m, min: 0.3}
  - {metric: static_support_margin_min_m, min: 0.02}
  - {metric: knee_recontacts, max: 0}
  - {metric: standup_failures, max: 0}
  - {metric: handoff_com_x_m, min: -0.005, max: 0.005}
  - {metric: com_height_end_m, min: 0.71, max: 0.73}
  - {metric: distance_after_standup_m, min: 1.0}
  - {metric: final_mode, equals: balance}
