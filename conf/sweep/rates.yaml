# @package hydra.sweeper
# The navigation and discovery rates on the 100-episode sets, training and unseen obstacles,
# 3 seeds (the table of the issue that compared ATTN with the paper):
#   attn eval sweep sweep=rates agent=attn [checkpoint=...]
name: rates
description: navigation and discovery, training and unseen obstacles, 3 seeds, 100 episodes
common: ["agent=attn", "seed=0,1,2", "episode_set=large"]
blocks:             # paper blocks by name (attn_cli/evaluation/blocks.py) or lists of overrides
  - rates
