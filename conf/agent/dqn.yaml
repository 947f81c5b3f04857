# DQN on the ATTN network and training loop (epsilon-greedy, no prioritized replay).
defaults:
  - attn
  - _self_
name: dqn
algo: dqn
prioritized: false
