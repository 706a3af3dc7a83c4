# The data candidate "paper_episodes" of PROTOCOL 25's rule, merged over config/config.yaml for every model
# alike: the paper's 2,400 training episodes in place of the default's 1,200 (the same modes, laws and flows;
# the training steps and batch unchanged, so each window is seen about half as often).
data:
  train_episodes: 2400
