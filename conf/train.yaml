# `attn train`: train an agent on the target-tracking environment.
#   attn train                                   # ATTN, seed 0, the paper's 30K steps
#   attn train seed=1 total_steps=100000
#   attn train env=two_target                    # the two-target model (q = 0.2, nu_max = 1)
#   attn train agent=ddqn
#   attn train resume=outputs/train/attn/<run>   # continue a run (total_steps may change)
defaults:
  - env: default      # the paper's training setting (q = 0.5, nu_max = 3.5)
  - map: dynamic      # random maps of the 8 training obstacles
  - agent: attn       # attn | dqn | ddqn
  - _self_

seed: 0
total_steps: 30000
stop_at: null         # save and stop at this step (preemptible jobs); resume later
eval_every: 500       # steps between evaluations (an "epoch")
eval_episodes: 5      # validation episodes per task (0: no evaluation)
eval_tasks: auto      # auto: in_sight, navigation, discovery (1 target) | two_target (2)
checkpoint_every: 500 # steps between full training states (a multiple of the episode length)
select: best          # model.pt = best: the best validation score | last: the final weights
threads: 1            # torch threads
resume: null          # a run folder or its checkpoint.pt
progress: true
tensorboard: true     # also write TensorBoard events when tensorboard is installed
hydra:
  run:
    dir: outputs/train/${agent.name}/${now:%Y-%m-%d_%H-%M-%S}_seed${seed}
  job:
    name: train
    chdir: false
  help:
    app_name: attn train
