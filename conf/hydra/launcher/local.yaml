# @package hydra.launcher
# Local processes through joblib (the default of `attn eval sweep`); n_jobs from the top-level
# `n_jobs` key, so `attn eval sweep n_jobs=4` works.
defaults:
  - joblib
n_jobs: ${n_jobs}
