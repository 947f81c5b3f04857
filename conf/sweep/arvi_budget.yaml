# @package hydra.sweeper
# ARVI's navigation rate against its search budget (nodes per plan, deterministic), since the
# paper's ARVI figures (40 % and 60 %) depend on how much search it got:
#   attn eval sweep sweep=arvi_budget n_jobs=2
name: arvi_budget
description: ARVI on navigation, node budgets 1e3 to 3e5, 10 episodes, 1 seed
common: ["agent=arvi", "agent.budget_s=null", "agent.budget_nodes=1000,3000,10000,30000,100000,300000", "seed=0", "episode_set=paper"]
blocks:
  - [task=navigation, "task.map=dynamic,unseen"]
aggregate: false
