# The motion library's crawl_to_kneel played backwards: from kneeling on wheels and
# knee pads down onto the hands and into the crawling posture at H_torso = 0.35 m, where
# the supervisor hands over to the crawl controller.
description: "kneeling to crawling by the motion library (crawl_to_kneel reversed), statically stable throughout"
duration_s: 11.0
robot:
  initial: {mode: kneel}
operator:
  timeline:
    - {t_s: 1.0, request: kneel_to_crawl}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: static_support_margin_min_m, min: 0.02}
  - {metric: final_mode, equals: crawl}
