# In-sight tracking (paper Sec. V-C, Fig. eval_qv). Published parameters: coco66/ttenv
# `pub/eval_params.py` (branch dev), `TTENV_TEST_SET_PUB` and `TTENV_TEST_SET_PUB_MORE`.
# The distances are measured to the *belief* as in the reference code: the belief starts 3-10 m
# from the robot in line of sight, the target 0-3 m beyond it (so 3-13 m from the robot).
# Episode parameters a task does not set take EpisodeParams' defaults (attn_cli/env/params.py).
defaults:
  - /schema/task_episode@_here_
  - _self_
name: in_sight
map: dynamic
num_targets: 1
q: 0.2            # true target noise constant (swept: 0.02, 0.1, 0.2, 1.0, 2.0)
q_b: 0.5          # belief noise constant, the training value as in the paper; null = q (reference code)
nu_max: 3.0       # target speed cap [m/s] (swept: 2.5 ... 3.5)
a2b_dist: [3.0, 10.0]
a2b_angle: [-3.141592653589793, 3.141592653589793]
b2t_dist: [0.0, 3.0]
b2t_angle: [-1.5707963267948966, 1.5707963267948966]
blocked: false    # belief and target both in line of sight at the start
