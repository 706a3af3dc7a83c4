# Seeds overlay: three training seeds instead of one, over any profile; over another profile, one flag with both
# files (a second --configfile flag would replace the first):
#   .venv/bin/snakemake --cores 2 all --configfile config/seeds.yaml
#   .venv/bin/snakemake all --configfile config/paper.yaml config/seeds.yaml --profile profiles/gpu
# Each model is trained, evaluated, ablated and planned once per seed, as separate cached jobs (seed 0 under
# results/, seeds 1 and 2 under results/seeds/1 and results/seeds/2); the claims check then resamples seeds, then
# episodes within a seed, and its summary says how many seeds it rests on (paper/PROTOCOL.md, section 22).
# Three times the learned half of the run: about 3 h on the default profile's 2-core laptop.

train:
  seeds: [0, 1, 2]
