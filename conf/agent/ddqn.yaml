# Double DQN: the online network picks the next action, the target network values it.
defaults:
  - dqn
  - _self_
name: ddqn
algo: ddqn
