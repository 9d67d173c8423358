# The lowest passage the crawling robot passes: 0.39 m of clearance. The torso goes to
# the bottom of its reach, H_torso = 0.31 m (the elbows at their 150 deg limit, (16)
# and (21)), which puts the top of the torso (0.16 m thick) at 0.39 m: the robot passes
# with under a millimetre to spare, and touches a 0.385 m ceiling
# (benchmarks/sweep_crawl.py). It starts at 0.40 m, 1.1 m short of the entrance, and
# lowers its torso while it drives in, following the centreline on its pose estimate.
description: "crawl through the lowest passage the robot passes: 0.39 m clearance, torso at its minimum 0.31 m"
duration_s: 22.0
world:
  tunnels:
    - start: {x_m: 2.0, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.39
      width_m: 0.80
      segments:
        - {straight_m: 2.5}
robot:
  initial: {mode: crawl, torso_height_m: 0.40}
operator:
  timeline:
    - {t_s: 0.0, torso_height_m: 0.31}
  path: {follow_tunnel: 0, speed_mps: 0.3}
expectations:
  - {metric: passed, equals: true}
  - {metric: tunnel_contacts, max: 0}
  - {metric: body_contacts, max: 0}
  - {metric: fell, equals: false}
  - {metric: min_clearance_m, min: 0.0}
