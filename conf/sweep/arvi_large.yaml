# @package hydra.sweeper
# ARVI on the 100-episode sets where RESULTS.md compares it with the shipped models: navigation
# at 1e5 nodes per plan (deterministic; on the plateau of sweep=arvi_budget), the three
# two-target q and two in-sight points at the paper's 0.5 s per plan, seed 0:
#   attn eval sweep sweep=arvi_large n_jobs=2
name: arvi_large
description: ARVI, 100 episodes, seed 0 (navigation at 1e5 nodes, two targets, in sight at q 0.02 and 0.1)
common: ["agent=arvi", "seed=0", "episode_set=large"]
blocks:
  - [task=navigation, "task.map=dynamic,unseen", agent.budget_s=null, agent.budget_nodes=100000]
  - two_target
  - [task=in_sight, "task.q=0.02,0.1", task.nu_max=3.0]
