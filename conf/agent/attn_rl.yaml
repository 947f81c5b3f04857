# ATTN learned from the reward alone: PPO on the ATTN network (attn_cli/agents/ppo.py) with the
# return normalized (agent.reward_norm), a per-episode count bonus for newly scanned cells
# while no target is in sight (agent.count_bonus) and a further -4 per collision
# (agent.collision_shaping), both in training only. No demonstrations, teacher
# labels or teacher actions: the shipped models' yaml (attn_cli/data/models/attn_rl_*.yaml)
# holds each one's exact command and full config.
#   attn eval agent=attn_rl task=discovery          # the shipped RL-only models
#   attn train agent=attn_rl num_envs=16 episode_mix.navigation=0.33 \
#     episode_mix.discovery=0.33 total_steps=2000000 eval_every=200000 eval_episodes=50
# trains the shipped recipe (its PPO keys below; override any as agent.KEY=VALUE); the shipped
# models are each run's last.pt, at the end of the learning rate's annealing.
defaults:
  - /schema/ppo@_here_
  - _self_
name: attn_rl
reward_norm: true
count_bonus: 0.01
collision_shaping: 4.0
num_steps: 128
num_minibatches: 8
test_eps: 0.05          # epsilon-greedy on the policy's logits, as the value learners
