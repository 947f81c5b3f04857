# @package hydra.sweeper
# The paper's two-target configurations only, for one two-target model:
#   attn eval sweep sweep=two_target agent=attn checkpoint=outputs/train/attn/<run>
name: two_target
description: two-target configurations, 3 seeds, 10 episodes
common: ["agent=attn", "seed=0,1,2", "episode_set=paper"]
blocks:             # paper blocks by name (attn_cli/evaluation/blocks.py) or lists of overrides
  - two_target
