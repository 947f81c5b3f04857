# @package hydra.sweeper
# Paper Fig. visit_freq_map: the areas ATTN and ARVI scan over 20 discovery episodes on the empty
# map (no obstacles, so only exploration counts). `make reproduce-figures` runs it into the paper
# sweep's folder, whose aggregate draws visit_freq_map.png from these jobs' episode traces.
name: scanned_area
description: ATTN and ARVI, 20 discovery episodes on the empty map (Fig. visit_freq_map)
common: ["agent=attn,arvi", "seed=0", "episode_set=large", "episodes=20"]
blocks:
  - [task=discovery, task.map=empty]
