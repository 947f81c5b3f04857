# ATTN: the CNN+MLP Q-network trained with Deep ADFQ (attn_cli/agents/). Defaults: the
# reference hyperparameters (coco66/ADFQ `deep_adfq/run_tracking.py`) except noise and varth
# (below), as the shipped models were trained. Evaluation uses only `test_eps` (and
# checkpoint=PATH at the top level; without it, the models the repository ships).
name: attn
algo: adfq              # adfq | dqn | ddqn
gamma: 0.99
lr: 1.0e-3              # Adam
batch_size: 32
buffer_size: 5000
prioritized: true       # proportional prioritized replay
per_alpha: 0.6
per_beta0: 0.4          # importance exponent, linear to 1.0 over the run
per_eps: 1.0e-6
learning_starts: 500
train_freq: 1
n_step: 1               # n-step transitions: the discounted sum of n rewards, then gamma**n (1: the paper)
target_update_freq: 500 # >= 1: hard copy every so many steps; < 1: Polyak rate per step
grad_clip: 10.0         # per-tensor gradient norm; null: none
hiddens: [512, 512, 512]
normalize_features: true  # divide features by fixed scales (false: raw, as the reference)
dueling: false          # mean Q = V(s) + A(s, a) - mean A (Wang et al. 2016; the reference: off)
# Deep ADFQ. The reference used noise 1.0 and varth 1e-10 (agent=attn_reference): its
# posterior variance collapses and the update's rate var / (var + v + noise) goes to 0, so
# learning stops within 30K steps. A floor of 0.01 with noise 0.01 keeps the rate >= 1/3.
noise: 0.01             # nu
varth: 0.01             # variance floor; sigma is clipped to [sqrt(varth), sd_max]
sd_max: 1.0e+5
init_mean: 1.0          # every Q starts as N(init_mean, init_sd^2)
init_sd: 10.0
thompson: independent   # independent: one draw per action | shared: the reference's single draw
# DQN / Double DQN only: linear epsilon schedule
eps_start: 1.0
eps_end: 0.02
eps_fraction: 0.1
# evaluation
test_eps: 0.05          # epsilon-greedy on the mean Q, as the reference evaluated (0: greedy)
