# @package hydra.launcher
# Slurm through submitit (hydra-submitit-launcher): one Slurm array per sweep, one task per
# job; the sweep report is written on the submitting machine when every job has returned.
#   python -m framework run -m hydra/launcher=slurm hydra.launcher.partition=PART \
#     +experiment=sphere task=random_pairs 'task.pair=range(20)' strategy=cost_optimal,distance,static
# Keep cache_dir on a file system every node sees (the cache's locks are lock files).
defaults:
  - submitit_slurm
  - _self_
timeout_min: 120
cpus_per_task: 2
mem_gb: 8
tasks_per_node: 1
nodes: 1
# at most this many jobs of the array run at once
array_parallelism: 32
# requeue a job that hits the time limit once
max_num_timeout: 1
setup:
  - export OMP_NUM_THREADS=${hydra.launcher.cpus_per_task}
