# @package hydra.sweeper
# The main job (`attn eval sweep`): every configuration of the paper's sweeps, the baselines
# and the shipped ATTN model (seed 0), the paper's 10 episodes per configuration. Under a
# minute on a laptop (ARVI, 0.5 s per plan, is in the `paper` and `large` presets).
name: default
description: all paper configurations, random, greedy and attn, 1 seed, 10 episodes
common: ["agent=random,greedy,attn", "seed=0", "episode_set=paper"]
blocks:
  # In-sight tracking: q at nu_max = 3.0, then nu_max at q = 0.2 (Fig. eval_qv).
  - [task=in_sight, "task.q=0.02,0.1,0.2,1.0,2.0", task.nu_max=3.0]
  - [task=in_sight, task.q=0.2, "task.nu_max=2.5,2.75,3.25,3.5"]
  # Navigation and discovery on training and unseen obstacles (Fig. eval_discovery).
  - ["task=navigation,discovery", "task.map=dynamic,unseen"]
  # Two targets (Figs. multi_target_eval, eval_multi_distance).
  - [task=two_target, "task.q=0.002,0.02,0.2"]
