# The paper's two-target training setting (q = q_b = 0.2, nu_max = 1.0, shorter ranges).
defaults:
  - default
  - _self_
num_targets: 2
q: 0.2
nu_max: 1.0
a2b_dist: [5.0, 10.0]
b2t_dist: [0.0, 10.0]
