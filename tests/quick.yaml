# Merged over config/config.yaml and config/test.yaml by the tests whose subject is the workflow's machinery
# (a run killed and resumed, the SLURM profile, the thread count, refusals of bad files), not what the models
# learn: the test profile's training cut to 6 steps of batch 4, so those runs cost seconds. The test profile
# itself trains enough for the held-out learning test (tests/test_train.py).
train:
  steps: 6
  batch: 4
  checkpoint_every: 2
  log_every: 2
