# @package hydra.sweeper
# The main job (`attn eval sweep`): every configuration of the paper's sweeps, the baselines
# and the shipped ATTN model (seed 0), the paper's 10 episodes per configuration. Under a
# minute on a laptop (ARVI, 0.5 s per plan, is in the `paper` and `large` presets).
name: default
description: all paper configurations, random, greedy and attn, 1 seed, 10 episodes
common: ["agent=random,greedy,attn", "seed=0", "episode_set=paper"]
blocks:             # paper blocks by name (attn_cli/evaluation/blocks.py) or lists of overrides
  # In-sight tracking: q at nu_max = 3.0, then nu_max at q = 0.2 (Fig. eval_qv).
  - in_sight_q
  - in_sight_nu
  # Navigation and discovery on training and unseen obstacles (Fig. eval_discovery).
  - rates
  # Two targets (Figs. multi_target_eval, eval_multi_distance).
  - two_target
