# Overlay: the reference run's trained models in place of training (PROTOCOL 24). Every stage after training runs
# as usual, so a run from these models on the reference's machine kind equals the reference's prediction, planning
# and claims byte for byte (`flowmo compare reference/default results` says so):
#   .venv/bin/snakemake --cores 2 all --configfile config/config.yaml config/from-reference.yaml
# Each model file is checked against the sha256 that reference/default/manifest.json records, and against this
# profile's image size, windows, architecture and training steps (the default's).
train:
  from: reference/default
