# The robot changes mode by itself (autonomy): the operator only says "drive on at
# 0.6 m/s". It sees the tunnels ahead with its head rangefinder: the first (0.50 m) is
# too low to pass balanced, so it slows, kneels, changes to crawling and crawls in; the
# second (0.43 m), a metre on, needs a lower torso, set from the underside it measures.
# Past it the way is clear for metres: it kneels, stands up and drives on balanced, until
# the third (0.36 m, below the lowest crawl, 0.39 m): the front face of its roof, seen
# from above, reaches below what crawling needs, and it stops in front of it.
description: "autonomy: two tunnels of different clearance crawled through, a stand-up on the open stretch, a third tunnel too low to pass stopped before"
duration_s: 110.0
world:
  tunnels:
    - start: {x_m: 4.0, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.50
      width_m: 0.8
      segments: [{straight_m: 1.5}]
    - start: {x_m: 6.5, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.43
      width_m: 0.8
      segments: [{straight_m: 1.5}]
    - start: {x_m: 15.0, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.36
      width_m: 0.8
      segments: [{straight_m: 1.0}]
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
sensors:
  rangefinders:
    - {part: urg_04lx}
operator:
  timeline:
    - {t_s: 1.0, v_mps: 0.6, ramp_s: 1.0}
autonomy: {enabled: true}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: tunnel_contacts, max: 0}
  - {metric: tunnels_passed, equals: 2}
  - {metric: ready_before_mouth_m, min: 0.3}
  - {metric: stopped_before_m, min: 0.1}
  - {metric: standup_failures, max: 0}
  - {metric: knee_recontacts, max: 0}
