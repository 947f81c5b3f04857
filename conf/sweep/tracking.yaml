# @package hydra.sweeper
# In-sight tracking at the paper's 9 (q, nu_max) points and two targets at its 3 q values, on
# the 100-episode sets, 3 seeds:  attn eval sweep sweep=tracking agent=attn [checkpoint=...]
name: tracking
description: in-sight (9 points) and two-target (3 points), 3 seeds, 100 episodes
common: ["agent=attn", "seed=0,1,2", "episode_set=large"]
blocks:
  - [task=in_sight, "task.q=0.02,0.1,0.2,1.0,2.0", task.nu_max=3.0]
  - [task=in_sight, task.q=0.2, "task.nu_max=2.5,2.75,3.25,3.5"]
  - [task=two_target, "task.q=0.002,0.02,0.2"]
