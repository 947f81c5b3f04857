# @package hydra.sweeper
# The paper's single-target configurations only, for one single-target model:
#   attn eval sweep sweep=single_target agent=attn checkpoint=outputs/train/attn/<run> seed=0
name: single_target
description: in-sight, navigation and discovery configurations, 3 seeds, 10 episodes
common: ["agent=attn", "seed=0,1,2", "episode_set=paper"]
blocks:             # paper blocks by name (attn_cli/evaluation/blocks.py) or lists of overrides
  - in_sight_q
  - in_sight_nu
  - rates
