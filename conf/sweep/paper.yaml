# @package hydra.sweeper
# The paper's protocol: every configuration, three seeds, the paper's 10 episodes.
# `make reproduce-figures` runs this with every agent the project has.
name: paper
description: all paper configurations, 3 seeds, the paper's 10 episodes
common: ["agent=random,greedy,arvi,attn", "seed=0,1,2", "episode_set=paper"]
blocks:
  - [task=in_sight, "task.q=0.02,0.1,0.2,1.0,2.0", task.nu_max=3.0]
  - [task=in_sight, task.q=0.2, "task.nu_max=2.5,2.75,3.25,3.5"]
  - ["task=navigation,discovery", "task.map=dynamic,unseen"]
  - [task=two_target, "task.q=0.002,0.02,0.2"]
