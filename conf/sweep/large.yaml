# @package hydra.sweeper
# Tight comparisons: every configuration on its 100-episode set, three seeds.
name: large
description: all paper configurations, 3 seeds, 100 episodes
common: ["agent=random,greedy,arvi,attn", "seed=0,1,2", "episode_set=large"]
blocks:             # paper blocks by name (attn_cli/evaluation/blocks.py) or lists of overrides
  - in_sight_q
  - in_sight_nu
  - rates
  - two_target
