# @package hydra.sweeper
# The paper's single-target configurations only, for one single-target model:
#   attn eval sweep sweep=single_target agent=attn checkpoint=outputs/train/attn/<run> seed=0
name: single_target
description: in-sight, navigation and discovery configurations, 3 seeds, 10 episodes
common: ["agent=attn", "seed=0,1,2", "episode_set=paper"]
blocks:
  - [task=in_sight, "task.q=0.02,0.1,0.2,1.0,2.0", task.nu_max=3.0]
  - [task=in_sight, task.q=0.2, "task.nu_max=2.5,2.75,3.25,3.5"]
  - ["task=navigation,discovery", "task.map=dynamic,unseen"]
