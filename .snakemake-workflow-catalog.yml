# The Snakemake workflow catalog's description of this workflow.
usage:
  mandatory-flags:
    desc: >-
      Run from the repository root with the project's environment: `bash install.sh` creates .venv, then
      `.venv/bin/snakemake --cores 2 all` runs the default profile. The paper profile adds
      `--configfile config/paper.yaml --profile profiles/gpu` (or profiles/slurm).
    flags: "--cores 2"
  software-stack-deployment:
    conda: true
  report: true
