# Snakemake profile for one workstation with a GPU (for example 16 cores and one 80 GB GPU):
#
#   .venv/bin/snakemake all --configfile config/paper.yaml --profile profiles/gpu
#
# Every entry is a snakemake command-line option without its leading dashes; the command line overrides
# them. Nothing here changes an output: it says how many jobs run at once and with how many threads.
#
# What it bounds. The rules that run torch on the device (train, evaluate, ablation, probes and
# plan_cell_learned) each declare `resources: gpu=1`; this profile makes `gpu` a resource of 1, so those jobs
# run one at a time and the other cores go to the rest (the 320 LOS cells, data, tables, figures). Without
# it, four paper-size trainings would start on the one GPU together (FlowMo-WM's step alone peaks at about
# 10.7 GB at 160 px, PlaNet/RSSM's would need about 46 GB unsplit), and `train.micro_batch: auto` would size
# each from a "free memory" the others are still filling. One at a time, `auto` sees the whole device.
#
# Several GPUs: give their number, `--resources gpu=2`. At most that many GPU jobs then run at once, and each
# takes a GPU of its own: before torch starts CUDA, the job locks the first free GPU's lock file
# (.snakemake/flowmo/gpu-locks/<gpu>.lock, held until it exits) and sets CUDA_VISIBLE_DEVICES to it alone
# (flowmo.device.claim_gpu). A job started with CUDA_VISIBLE_DEVICES already set picks among those GPUs.
#
# Without CUDA it stops. A run given GPUs (this profile's `gpu=1`, or `--resources gpu=N`) stops at its first
# torch job where torch sees no CUDA device, its log naming the fix (a CPU build of torch: `bash install.sh
# --gpu`; a CUDA build: the driver), rather than train at the paper's sizes on the CPU for days; so does any
# run whose config says `train.device: cuda` (flowmo.device.require_cuda). FLOWMO_REQUIRE_CUDA=0 in the
# environment runs the torch jobs on the CPU anyway.
#
# No `group:` here: Snakemake runs each job of a group as its own process, so grouping learned cells would
# not save their start-up (importing torch and creating a CUDA context, a few seconds a cell); a cell
# already batches its 50 episodes into one decision of 50 x 512 candidates, which is enough to fill a GPU.

cores: all                       # every core: GPU jobs take theirs (set-threads), LOS cells one each
resources:
  - gpu=1                        # the number of GPUs: at most this many GPU jobs at once
rerun-incomplete: true           # a job killed mid-way (a reboot, out of memory) is rerun, not trusted
printshellcmds: true             # the flowmo command of each job in the log

# Each rule's threads become its torch threads (`flowmo ... --threads`). A GPU job's CPU threads only feed
# the device (the batches are assembled and rendered on it), so a few are enough; the rest of the cores run
# LOS cells, one thread each, beside it.
set-threads:
  generate_dataset: 2
  train: 4
  evaluate: 4
  ablation: 4
  probes: 4                      # the ridge fits run on the CPU
  plan_cell_learned: 1
  plan_cells_learned: 1           # the same cells, planned together (plan.group_flows: true)
