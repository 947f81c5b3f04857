# Oracle (attn_cli/policies/search.py): walks the shortest path to the TRUE target until it
# is first seen, then tracks. It cheats: its discovery rate bounds what a policy can reach
# with these motion primitives, horizon and maps on an evaluation set.
name: oracle
standoff: 2.0
heading_weight: 0.5
clearance_cost: 2.0
replan_dist: 2.0
edge_cost: 0.0
