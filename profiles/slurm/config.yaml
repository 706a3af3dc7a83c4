# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, installed by install.sh):
#
#   .venv/bin/snakemake all --configfile config/paper.yaml --profile profiles/slurm
#
# Every entry is a snakemake command-line option without its leading dashes; the command line overrides
# them. Set your cluster's account and partitions below (or with --default-resources on the command line).

executor: slurm                  # submit every job with sbatch (snakemake-executor-plugin-slurm)
jobs: 64                         # at most this many SLURM jobs queued or running at once
latency-wait: 60                 # seconds to wait for a job's outputs to appear on the shared filesystem
rerun-incomplete: true           # a job killed by the scheduler (time, memory) is rerun, not trusted
retries: 1                       # one more try for a failed job (for example on a preempted node)
printshellcmds: true             # the flowmo command of each job in the log

default-resources:
  # slurm_account: my_account    # your account (or slurm-no-account below)
  # slurm_partition: my_queue    # your default partition; unset: the cluster's default
  runtime: 20                    # minutes per job unless a rule says otherwise
  mem_mb: 2000                   # memory per job [MB]
  cpus_per_task: 1

# Each rule's threads become its cpus_per_task; torch threads follow them (`flowmo ... --threads`).
set-threads:
  generate_dataset: 2
  train: 8                       # each of the four models' training jobs
  evaluate: 4                    # each model's evaluation job
  ablation: 4
  probes: 4

set-resources:
  generate_dataset:              # the paper's datasets: about 3 s each, 2 GB of states
    runtime: 10
    mem_mb: 8000
  # The GPU: the workflow's torch-on-device rules (train, evaluate, ablation, probes, plan_cell_learned) declare
  # `resources: gpu=1` themselves, and the plugin passes it as --gpus=1 (its standard resource; setting `gres`
  # as well is refused as ambiguous). For a GPU model, add gpu_model: "a100" under a rule here.
  train:                         # 20,000 steps of batch 256 at 160 px: one GPU for each model's job
    runtime: 720                 # minutes (12 h); a job that runs out resumes from its checkpoint when rerun
    mem_mb: 32000
  evaluate: &evaluation          # 16,384 windows
    runtime: 60
    mem_mb: 16000
  ablation: *evaluation
  probes: *evaluation
  plan_cell_learned:             # one learned cell of 50 episodes on a GPU (about 1-2 min each, estimated)
    runtime: 30
    mem_mb: 8000
  plan_cells_learned:            # plan.group_flows: true, a method's ten cells of one boat and task together
    runtime: 120
    mem_mb: 8000
  plan_cell_los:                 # a LOS cell: numpy only, seconds
    runtime: 5
    mem_mb: 1000

# The 640 small cell jobs go to SLURM in groups: each submission runs this many cells one after another
# (group-components), so the scheduler sees 40 + 16 submissions instead of 640.
groups:
  plan_cell_los: los_cells
  plan_cell_learned: learned_cells
  los_calibration: report
  failure_by_strength: report
  figure: report                 # every figure (one rule, by wildcard)
  table: report                  # every table
  table_of_csv: report
  paper_numbers: report
  claims: report
group-components:
  los_cells: 8                   # 320 LOS cells in 40 submissions
  learned_cells: 20              # 320 learned cells in 16 GPU submissions (one cell at a time)
  report: 1000                   # a bound, not a count: every table and figure job in one submission

# Clusters without SLURM accounting (slurmdbd): the plugin's default status query (sacct) then never sees
# the jobs finish, so ask squeue; and submit without an account.
# slurm-status-command: squeue
# slurm-no-account: true
