# `attn train`: train an agent on the target-tracking environment.
#   attn train                                   # ATTN, seed 0, the paper's 30K steps
#   attn train seed=1 total_steps=100000
#   attn train env=two_target                    # the two-target model (q = 0.2, nu_max = 1)
#   attn train agent=ddqn
#   attn train agent=ppo num_envs=8 agent.reward_norm=true   # PPO on 8 simulators
#   attn train resume=outputs/train/attn/<run>   # continue a run (total_steps may change)
defaults:
  - env: default      # the paper's training setting (q = 0.5, nu_max = 3.5)
  - map: dynamic      # random maps of the 8 training obstacles
  - agent: attn       # attn | dqn | ddqn | ppo
  - /schema/train_run@_here_  # RunConfig's defaults
  - override hydra/job_logging: attn   # the job's log is made at its first record
  - _self_

# The run's settings (seed, total_steps, eval_every, eval_episodes, collision_cost, select,
# frozen_fraction, ...) and their defaults: attn_cli.agents.config.RunConfig, pulled in above.
resume: null          # a run folder or its checkpoint.pt | auto: this run's folder if it holds one (sweeps)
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
        exclude_keys: [n_jobs, progress, threads, hydra/launcher, tensorboard, resume, stop_at, device]
  help:
    app_name: attn train
