# ARVI (Anytime Reduced Value Iteration), the paper's planning baseline (attn_cli/planners/arvi.py).
# mode: ttenv = the configuration and quirks of the implementation the ATTN authors ran;
# paper = a proper SE(2) metric, finite eps with a PSD redundancy test. Any ARVIConfig key
# may be given here or on the command line (agent.budget_s=0.2, +agent.budget_nodes=20000).
name: arvi
mode: ttenv
horizon: 12
delta: 3.0
budget_s: 0.5          # wall time per plan (after the greedy pass); null: none
budget_nodes: null     # a node budget instead (deterministic): e.g. 60000
n_controls: 5          # planned controls executed before re-planning
