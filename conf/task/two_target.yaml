# Two targets (paper Sec. V-E, "Results in Two-Target Domains"; Figs. multi_target_eval and
# eval_multi_distance). The published MULTI_TEST_SET: b2t 0-3 m and no occlusion constraint;
# the trajectory generator's final version used b2t 10-15 m instead (`TTENV_MULTI_TEST_SET_2`
# in coco66/ttenv `pub/eval_params.py`, used by `pub/gen_trajectory.py`, branch dev), so which
# one the paper used is ambiguous.
# Episode parameters a task does not set take EpisodeParams' defaults (attn_cli/env/params.py).
defaults:
  - /schema/task_episode@_here_
  - _self_
name: two_target
map: dynamic
num_targets: 2
q: 0.2            # swept: 0.002, 0.02, 0.2
q_b: 0.2          # the two-target training value; null = q (reference code)
nu_max: 1.0
a2b_dist: [3.0, 10.0]
a2b_angle: [-3.141592653589793, 3.141592653589793]
b2t_dist: [0.0, 3.0]
b2t_angle: [-1.5707963267948966, 1.5707963267948966]
blocked: null
