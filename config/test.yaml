# Test profile: tiny, for the test suite (the whole pipeline end to end in about 4 minutes on 2 cores).
# Merged over config/config.yaml: only what differs from the default is listed.

data:
  train_episodes: 20
  test_episodes: 10
  steps: 120

render:
  size: 24

windows:
  horizon: 20

train:                           # enough for a model to beat the workspace-centre predictor on held-out
  steps: 500                     # windows (tests/test_train.py); the tests of the workflow's machinery cut
  batch: 8                       # it to 6 steps of batch 4 (tests/quick.yaml)
  pool: 256
  checkpoint_every: 100
  log_every: 10

eval:
  windows: 96
  batch: 32
  bootstrap: 50

ood:                             # each flows-outside-training split, tiny
  splits:
    stronger: {episodes: 6, windows: 48}
    sharper: {episodes: 6, windows: 48}

plan:                            # 8 methods x 2 boats x 1 task x 2 families = 32 cells of 1 episode
  episodes: 1
  tasks: [reach]
  group_flows: false             # one job per learned cell, which the suite compares grouping with
  flows: [none, uniform]
  ladder:
    episodes: null               # every episode of the grid's (one per cell)
    response_every: 5            # every decision
  planner:
    candidates: 8
    horizon: 5
    iterations: 1
    elites: 2
    carry_elites: 1
    replan_every: 5
