# Discovery (paper Sec. V-C, Fig. eval_discovery): the belief starts 3-10 m from the robot but the
# target 15-20 m beyond the belief, so reaching the belief does not find it.
# Episode parameters a task does not set take EpisodeParams' defaults (attn_cli/env/params.py).
defaults:
  - /schema/task_episode@_here_
  - _self_
name: discovery
map: dynamic      # dynamic (training obstacles) | unseen | novel (never trained on)
num_targets: 1
q: 0.2
q_b: 0.5          # null = q (reference code)
nu_max: 3.0
a2b_dist: [3.0, 10.0]
a2b_angle: [-3.141592653589793, 3.141592653589793]
b2t_dist: [15.0, 20.0]
b2t_angle: [-1.5707963267948966, 1.5707963267948966]
blocked: null     # no occlusion constraint
