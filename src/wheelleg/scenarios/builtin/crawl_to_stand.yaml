# Experiment 5.4 whole: from crawling on four limbs to balanced standing, then driving.
# One `stand` request: the supervisor first plays the motion library's crawl-to-kneel
# (Figures 10, 16; 8.5 s), waits for the kneeling robot to settle, then stands up
# (control/standup.py: the lean back until the knees leave the ground, the QP (30)-(31)
# to the mechanical median, the hand-over to balance), and the balance mode raises the
# CoM to 0.72 m. Then the operator drives 2 m forward at 0.5 m/s.
description: "Experiment 5.4 whole: crawling -> kneeling -> standing up -> driving 2 m balanced"
duration_s: 32.0
robot:
  initial: {mode: crawl, torso_height_m: 0.35}
operator:
  timeline:
    - {t_s: 1.0, request: stand}
    - {t_s: 24.0, v_mps: 0.5, ramp_s: 1.0}
    - {t_s: 28.0, v_mps: 0.0, ramp_s: 1.0}
expectations:
  - {metric: fell, equals: false}
  - {metric: body_contacts, max: 0}
  - {metric: static_support_margin_min_m, min: 0.02}
  - {metric: handoff_com_x_m, min: -0.005, max: 0.005}
  - {metric: handoff_vx_mps, min: -0.03, max: 0.03}
  - {metric: knee_recontacts, max: 0}
  - {metric: standup_failures, max: 0}
  - {metric: distance_after_standup_m, min: 1.9}
  - {metric: com_height_end_m, min: 0.71, max: 0.73}
  - {metric: final_mode, equals: balance}
