# Paper profile: the paper's protocol as this artifact implements it (a GPU machine or a SLURM cluster).
# Merged over config/config.yaml: only what differs from the default is listed.
# Not the paper's exact protocol: every profile, this one included, makes these choices of its own
# (flowmo.claims.verdicts.ARTIFACT_CHOICES; each with its reason in paper/PROTOCOL.md):
#   - GroupNorm after each encoder convolution (PROTOCOL 9)
#   - positions standardized in the loss by 2.887 m (PROTOCOL 10)
#   - the hull drawn with a red heading mark (PROTOCOL 7)
#   - iCEM-style sampling: coloured noise and elites carried between rounds (PROTOCOL 16)
#   - station keeping held for 30 steps (PROTOCOL 12)
#   .venv/bin/snakemake all --configfile config/paper.yaml --profile profiles/gpu     # one GPU workstation
#   .venv/bin/snakemake all --configfile config/paper.yaml --profile profiles/slurm   # a SLURM cluster

data:
  train_episodes: 2400           # 2400 x 300 = 720,000 transitions, 722,400 states
  test_episodes: 480             # 144,000 transitions

render:
  size: 160

train:
  steps: 20000
  batch: 256
  pool: 393216                   # drawn from the 501,600 valid windows
  checkpoint_every: 1000
  log_every: 50

eval:
  windows: 16384

ood:                             # the test split's sizes
  splits:
    stronger: {episodes: 480, windows: 16384}
    sharper: {episodes: 480, windows: 16384}

plan:
  group_flows: false             # one job per learned cell, as the paper's grid (PROTOCOL 21)
  rollout: torch                 # the rollouts on the GPU (ONNX Runtime's is a CPU path; PROTOCOL 21)
  episodes: 50                   # 8 methods x 2 boats x 4 tasks x 10 families = 640 cells x 50 episodes
  ceiling:
    episodes: 10                 # the ceiling's first 10 episodes of each cell: 400 of 2,000 per boat (PROTOCOL 16)
  ladder:
    episodes: 10                 # the ladder's, as the ceiling's (PROTOCOL 25)
  planner:
    candidates: 512
    horizon: 45
    iterations: 4
    elites: 64
    carry_elites: 32             # half the elites, as in the default profile
    replan_every: 1              # receding horizon: replan before every executed action
