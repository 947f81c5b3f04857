# @package hydra.sweeper
# In-sight tracking at the paper's 9 (q, nu_max) points and two targets at its 3 q values, on
# the 100-episode sets, 3 seeds:  attn eval sweep sweep=tracking agent=attn [checkpoint=...]
name: tracking
description: in-sight (9 points) and two-target (3 points), 3 seeds, 100 episodes
common: ["agent=attn", "seed=0,1,2", "episode_set=large"]
blocks:             # paper blocks by name (attn_cli/evaluation/blocks.py) or lists of overrides
  - in_sight_q
  - in_sight_nu
  - two_target
