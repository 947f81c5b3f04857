# `attn eval`: run one agent on one task's fixed evaluation episodes.
#   attn eval agent=greedy task=navigation task.map=unseen episode_set=large
defaults:
  - env: default      # simulator parameters not fixed by the task (sensor, margins, ...)
  - task: in_sight    # in_sight | navigation | discovery | two_target
  - agent: greedy     # random | greedy | arvi | attn | dqn | ddqn
  - override hydra/job_logging: attn   # the job's log is made at its first record
  - _self_

seed: 0               # seeds the policy's and the sensor's draws; the episodes are fixed
episode_set: paper    # paper: the paper's 10 episodes | large: 100 episodes | path/to/set.npz
checkpoint: null      # learned agents: a model file or run folder (null: the shipped model)
episodes: null        # evaluate only the first n episodes of the set
progress: true        # tqdm progress bar
video: 0              # MP4s (GIF without ffmpeg) of the first K episodes, next to episodes.csv
num_envs: 100         # episodes run side by side on the batched simulator (random, greedy and
                      # learned agents; 1: one at a time); the results do not depend on it
hydra:
  output_subdir: null   # the job writes .hydra/ itself once validated (attn_cli.config.record_job)
  run:
    dir: outputs/eval/${task.name}/${agent.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/multirun/eval/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${attn_dirname:${hydra.job.override_dirname}}
  job:
    name: eval
    chdir: false
    config:
      override_dirname:
        exclude_keys: [progress, n_jobs, sweep, video, num_envs]
  help:
    app_name: attn eval
