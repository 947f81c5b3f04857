# `attn simulate`: roll out a policy in the simulator and write per-episode results.
defaults:
  - env: default
  - map: dynamic
  - override hydra/job_logging: attn   # the job's log is made at its first record
  - _self_

seed: 0
episodes: 5
policy: random        # random | still
render: false         # save a PNG of each episode's last frame
video: 0              # MP4s (GIF without ffmpeg) of the first K episodes
hydra:
  output_subdir: null   # the job writes .hydra/ itself once validated (attn_cli.config.record_job)
  run:
    dir: outputs/simulate/${now:%Y-%m-%d_%H-%M-%S}
  job:
    name: simulate
    chdir: false
  help:
    app_name: attn simulate
