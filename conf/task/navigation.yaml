# Navigation (paper Sec. V-C, Fig. eval_discovery): belief 15-20 m away, target 0-3 m beyond
# it, both occluded at the start. The paper leaves q and nu_max unstated; the published code
# uses 0.2 and 3.0 (`TTENV_TEST_SET_PUB` in coco66/ttenv `pub/eval_params.py`, branch dev).
# Episode parameters a task does not set take EpisodeParams' defaults (attn_cli/env/params.py).
defaults:
  - /schema/task_episode@_here_
  - _self_
name: navigation
map: dynamic      # dynamic (training obstacles) | unseen | novel (never trained on)
num_targets: 1
q: 0.2
q_b: 0.5          # null = q (reference code)
nu_max: 3.0
a2b_dist: [15.0, 20.0]
a2b_angle: [-3.141592653589793, 3.141592653589793]
b2t_dist: [0.0, 3.0]
b2t_angle: [-1.5707963267948966, 1.5707963267948966]
blocked: true
