# `attn eval sweep`: a Hydra multirun of `attn eval` over a sweep preset (conf/sweep/).
#   attn eval sweep                         # the default preset, local joblib launcher
#   attn eval sweep sweep=paper n_jobs=8    # the paper's protocol on 8 processes
#   attn eval sweep hydra/launcher=slurm hydra.launcher.partition=...   # a SLURM cluster
# Re-running the same command skips finished jobs; results go to outputs/sweeps/<preset>/.
defaults:
  - eval
  - sweep: default
  - override hydra/sweeper: attn
  - override hydra/launcher: local   # joblib processes; or slurm, submitit_local
  - _self_

progress: false       # one bar per process would garble the terminal
n_jobs: -1            # processes of the local launcher; -1 = one per CPU
hydra:
  sweep:
    dir: outputs/sweeps/${hydra.sweeper.name}
    subdir: ${attn_dirname:${hydra.job.override_dirname}}
  job:
    name: eval_sweep
  help:
    app_name: attn eval sweep
