# ATTN: the CNN+MLP Q-network trained with Deep ADFQ (attn_cli/agents/). Its training
# hyperparameters and their defaults are attn_cli.agents.config.AgentConfig, pulled in here
# (`attn train --cfg job` prints them all; override any as agent.KEY=VALUE). Evaluation uses
# only `test_eps` (and checkpoint=PATH at the top level; without it, the shipped models).
# `attn train num_envs=N` steps N simulators together; agent.replay_ratio then sets the
# gradient steps per env step (docs/training.md).
defaults:
  - /schema/learner@_here_
  - _self_
name: attn
test_eps: 0.05          # epsilon-greedy on the mean Q, as the reference evaluated (0: greedy)
