# Fault injection: crawling along a straight line at 0.3 m/s, the left elbow's ball
# screw jams for 3 s: the joint holds its angle whatever its drive does. The crawl
# posture barely moves the elbow on the flat, so the robot crawls on.
description: "crawl at 0.3 m/s with the left elbow seized for 3 s"
duration_s: 7.0
robot:
  initial: {mode: crawl, torso_height_m: 0.35}
operator:
  path: {waypoints_m: [[0.0, 0.0], [3.0, 0.0]], speed_mps: 0.3}
disturbances:
  faults:
    - {kind: joint_stuck, t_s: 2.0, duration_s: 3.0, joint: left_elbow}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
