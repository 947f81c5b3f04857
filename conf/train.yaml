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
eval_every: 2500      # steps between validations (and snapshots)
eval_episodes: 50     # fixed validation episodes per task, disjoint from the evaluation sets (0: none)
eval_tasks: auto      # auto: in_sight, navigation, discovery (1 target) | two_target (2)
collision_cost: 0.02  # validation score = mean over tasks of J-bar / discovery rate - this x collisions per episode
snapshots: true       # keep each validated model as snapshots/step_NNNNNN.pt
frozen_fraction: null # fraction of training episodes whose targets stand still until first seen (null: env.frozen)
checkpoint_every: 500 # steps between full training states (a multiple of the episode length)
select: best          # model.pt = best: the best validation score | online: the best mean online return
                      # of the last 100 episodes (the reference's rule) | last: the final weights
threads: 1            # torch threads
resume: null          # a run folder or its checkpoint.pt | auto: this run's folder if it holds one (sweeps)
progress: true
tensorboard: true     # also write TensorBoard events when tensorboard is installed
n_jobs: 1             # processes of the local launcher under -m (hydra/launcher=local)
hydra:
  output_subdir: null   # the job writes .hydra/ itself once validated (attn_cli.config.record_job)
  run:
    dir: outputs/train/${agent.name}/${now:%Y-%m-%d_%H-%M-%S}_seed${seed}
  sweep:              # attn train -m seed=0,1,2 frozen_fraction=0,1: one folder per run
    dir: outputs/train_sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${attn_dirname:${hydra.job.override_dirname}}
  job:
    name: train
    chdir: false
    config:
      override_dirname:
        exclude_keys: [n_jobs, progress, threads, hydra/launcher, tensorboard, resume, stop_at]
  help:
    app_name: attn train
