# @package hydra.sweeper
# A smoke test in seconds: two in-sight configurations and navigation, 2 episodes each.
name: small
description: smoke test, 3 configurations, 2 episodes
common: ["agent=random,greedy", "seed=0", "episode_set=paper", "episodes=2"]
blocks:
  - [task=in_sight, "task.q=0.02,0.2", task.nu_max=3.0]
  - [task=navigation, task.map=dynamic]
