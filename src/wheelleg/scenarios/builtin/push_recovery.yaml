description: "Torso pushes of growing impulse (10 to 150 N s in 0.1 s), forward then backward, while balancing"
duration_s: 122.0
robot:
  initial: {mode: balance, pose: stand, com_height_m: 0.72}
disturbances:
  pushes:
    - {t_s: 2.0, body: torso, force_n: [100.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 6.0, body: torso, force_n: [-100.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 10.0, body: torso, force_n: [200.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 14.0, body: torso, force_n: [-200.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 18.0, body: torso, force_n: [300.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 22.0, body: torso, force_n: [-300.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 26.0, body: torso, force_n: [400.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 30.0, body: torso, force_n: [-400.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 34.0, body: torso, force_n: [500.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 38.0, body: torso, force_n: [-500.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 42.0, body: torso, force_n: [600.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 46.0, body: torso, force_n: [-600.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 50.0, body: torso, force_n: [700.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 54.0, body: torso, force_n: [-700.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 58.0, body: torso, force_n: [800.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 62.0, body: torso, force_n: [-800.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 66.0, body: torso, force_n: [900.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 70.0, body: torso, force_n: [-900.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 74.0, body: torso, force_n: [1000.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 78.0, body: torso, force_n: [-1000.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 82.0, body: torso, force_n: [1100.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 86.0, body: torso, force_n: [-1100.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 90.0, body: torso, force_n: [1200.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 94.0, body: torso, force_n: [-1200.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 98.0, body: torso, force_n: [1300.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 102.0, body: torso, force_n: [-1300.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 106.0, body: torso, force_n: [1400.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 110.0, body: torso, force_n: [-1400.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 114.0, body: torso, force_n: [1500.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
    - {t_s: 118.0, body: torso, force_n: [-1500.0, 0.0, 0.0], duration_s: 0.1, point_m: [0.0, 0.0, 0.25]}
expectations:
  - {metric: max_push_recovered_fwd_Ns, min: 30.0}
  - {metric: max_push_recovered_bwd_Ns, min: 30.0}
