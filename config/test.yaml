# Test profile: tiny, for the test suite (runs end to end in seconds).
# Merged over config/config.yaml: only what differs from the default is listed.

data:
  train_episodes: 20
  test_episodes: 10
  steps: 120

render:
  size: 24

windows:
  horizon: 20

train:
  steps: 6
  batch: 4
  pool: 256
  checkpoint_every: 2
  log_every: 2

eval:
  windows: 96
  batch: 32
  bootstrap: 50

plan:                            # 8 methods x 2 boats x 1 task x 2 families = 32 cells of 1 episode
  episodes: 1
  tasks: [reach]
  flows: [none, uniform]
  planner:
    candidates: 8
    horizon: 5
    iterations: 1
    elites: 2
    carry_elites: 1
    replan_every: 5
