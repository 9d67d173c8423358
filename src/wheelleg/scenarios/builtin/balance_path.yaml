# A closed course driven balanced by path following: a figure of eight on the map,
# 26.8 m of straights and two 270 deg arcs of 2 m radius, the first to the left, the
# second to the right, back to where it started. The robot follows it at 1 m/s from
# its own pose estimate (wheel odometry and the gyro, `control/pose.py`) with the
# course's curvature ahead as feed-forward (`control/path_tracker.py`); it is judged on
# where it really went: its axle's distance from the course, and how far its pose
# estimate is from the truth at the end.
description: "a figure-of-eight course driven balanced at 1 m/s by path following, turns both ways"
duration_s: 36.0
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
operator:
  path:
    start: {x_m: 0.0, y_m: 0.0, yaw_deg: 0.0}
    segments:
      - {straight_m: 2.0}
      - {arc_radius_m: 2.0, angle_deg: 270.0}
      - {straight_m: 4.0}
      - {arc_radius_m: 2.0, angle_deg: -270.0}
      - {straight_m: 2.0}
    speed_mps: 1.0
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: path_lateral_rms_m, max: 0.10}
  - {metric: distance_travelled_m, min: 26.0}
  - {metric: pose_error_final_pct, max: 1.0}
  - {metric: heading_error_final_deg, max: 2.0}
