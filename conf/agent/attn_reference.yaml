# ATTN with the reference code's exact Deep ADFQ hyperparameters (coco66/ADFQ
# `deep_adfq/run_tracking.py`: `--noise 1.0`, `--varth 1e-10`): noise 1.0 and a variance floor
# of 1e-10. Evaluate its models with agent=attn checkpoint=PATH.
defaults:
  - attn
  - _self_
noise: 1.0
varth: 1.0e-10
dueling: false          # the paper's plain head (`--dueling 0`)
