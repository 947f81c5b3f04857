# PPO on the ATTN network (attn_cli/agents/ppo.py): `attn train agent=ppo num_envs=8`. Its
# hyperparameters and their defaults are attn_cli.agents.ppo_config.PPOConfig, pulled in here
# (`attn train agent=ppo --cfg job` prints them all; override any as agent.KEY=VALUE).
# Evaluation (attn eval agent=ppo checkpoint=RUN) uses only `test_eps`: epsilon-greedy on the
# policy's logits, as the value learners are evaluated on their Q.
defaults:
  - /schema/ppo@_here_
  - _self_
name: ppo
