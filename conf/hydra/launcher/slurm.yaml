# @package hydra.launcher
# SLURM through submitit: `attn eval sweep hydra/launcher=slurm hydra.launcher.partition=P`.
# Every key of hydra-submitit-launcher's submitit_slurm is available; these are the ones a
# CPU evaluation job needs. Logs go to <sweep dir>/.submitit/.
defaults:
  - submitit_slurm
timeout_min: 120
cpus_per_task: 1
tasks_per_node: 1
mem_gb: 4
nodes: 1
array_parallelism: 64
partition: null
