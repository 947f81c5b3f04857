# @package hydra.sweeper
# Tight comparisons: every configuration on its 100-episode set, three seeds.
name: large
description: all paper configurations, 3 seeds, 100 episodes
common: ["agent=random,greedy,arvi,attn", "seed=0,1,2", "episode_set=large"]
blocks:
  - [task=in_sight, "task.q=0.02,0.1,0.2,1.0,2.0", task.nu_max=3.0]
  - [task=in_sight, task.q=0.2, "task.nu_max=2.5,2.75,3.25,3.5"]
  - ["task=navigation,discovery", "task.map=dynamic,unseen"]
  - [task=two_target, "task.q=0.002,0.02,0.2"]
