# Experiment 5.2 (Figure 13): the robot, already crawling, passes a low, narrow passage
# with a large-radius turn. The paper's channel is "30 cm x 80 cm x 60 cm"; here it is
# 0.60 m high and 0.80 m wide: 2 m straight, a 90 deg left curve of 2.5 m radius on the
# centreline, 1 m straight. The operator gives the tunnel's centreline as the path;
# the robot follows it on its own pose estimate at 0.35 m/s.
#
# The curve is tighter than hip roll turns the robot (about 3.0 m with the torso high,
# (17)-(20)), so the line followed is the smoothest one the walls leave room for, and
# the torso crawls near the top of its reach, 0.47 m (0.55 m to the top of the torso,
# 5 cm under the ceiling), where the legs are shortest and the turn tightest.
description: "Experiment 5.2: crawl through a 0.60 m x 0.80 m tunnel with a 90 deg, 2.5 m radius curve"
duration_s: 32.0
world:
  tunnels:
    - start: {x_m: 1.2, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.60
      width_m: 0.80
      segments:
        - {straight_m: 2.0}
        - {arc_radius_m: 2.5, angle_deg: 90.0}
        - {straight_m: 1.0}
robot:
  initial: {mode: crawl, torso_height_m: 0.47, x_m: 0.0, y_m: 0.0, yaw_deg: 0.0}
operator:
  path: {follow_tunnel: 0, speed_mps: 0.35}
expectations:
  - {metric: passed, equals: true}
  - {metric: tunnel_contacts, max: 0}
  - {metric: body_contacts, max: 0}
  - {metric: fell, equals: false}
