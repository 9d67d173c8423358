# Experiment 5.4, first part (Figures 10, 16): from crawling on four wheels to kneeling,
# by the motion library's stored trajectory (control/motion_library.py, CRAWL_TO_KNEEL):
# knees down, torso pushed up and back over the knees, hands up, upright. The CoM stays
# at least 20 mm inside the support of the contacts each segment keeps; when the motion
# is done the supervisor hands over to the kneeling hold.
description: "Experiment 5.4: crawling to kneeling by the motion library, statically stable throughout"
duration_s: 11.0
robot:
  initial: {mode: crawl, torso_height_m: 0.35}
operator:
  timeline:
    - {t_s: 1.0, request: crawl_to_kneel}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: static_support_margin_min_m, min: 0.02}
  - {metric: final_mode, equals: kneel}
