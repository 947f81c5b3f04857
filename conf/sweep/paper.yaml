# @package hydra.sweeper
# The paper's protocol: every configuration, three seeds, the paper's 10 episodes.
# `make reproduce-figures` runs this with every agent the project has.
name: paper
description: all paper configurations, 3 seeds, the paper's 10 episodes
common: ["agent=random,greedy,arvi,attn", "seed=0,1,2", "episode_set=paper"]
blocks:             # paper blocks by name (attn_cli/evaluation/blocks.py) or lists of overrides
  - in_sight_q
  - in_sight_nu
  - rates
  - two_target
