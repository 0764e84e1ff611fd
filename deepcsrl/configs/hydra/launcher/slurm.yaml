# A SLURM cluster (needs the sweep extra: pip install 'deepcsrl[sweep]'), one run per job:
#   deepcsrl-train -m hydra/launcher=slurm hydra.launcher.partition=cpu seed=0,1,2 +exp=adversary
# Every hydra.launcher.* option of hydra-submitit-launcher's submitit_slurm can be overridden.
defaults:
  - submitit_slurm

timeout_min: 60        # the deep defaults need ~15 minutes on 2 cores; leave room
cpus_per_task: 2       # one torch thread learns, the other certifies and logs
mem_gb: 8
tasks_per_node: 1
nodes: 1
max_num_timeout: 0     # no automatic resubmission (resume by hand with train.resume=true)
