description: "The mission: drive 3 m balanced on two wheels, kneel down, change to crawling, crawl through a 0.45 m passage"
duration_s: 58.0
world:
  tunnels:
    - start: {x_m: 5.3, y_m: 0.0, yaw_deg: 0.0}
      clearance_m: 0.45
      width_m: 0.8
      segments: [{straight_m: 2.5}]
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
operator:
  timeline:
    - {t_s: 1.0, v_mps: 1.0, ramp_s: 1.0}
    - {t_s: 4.0, v_mps: 0.0, ramp_s: 1.0}
    - {t_s: 8.0, request: kneel}
    - {t_s: 19.0, request: kneel_to_crawl}
    - {t_s: 29.0, torso_height_m: 0.33}
    - {t_s: 31.0, v_mps: 0.3}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: passed, equals: true}
  - {metric: tunnel_contacts, max: 0}
  - {metric: impact_vz_mps, min: -0.5, max: 0.5}
  - {metric: kneel_region_margin_m, min: 0.02}
  - {metric: support_margin_min_m, min: 0.02}
