# Workflow profile: Snakemake reads it on every run of this workflow (`snakemake --cores 2 all` needs no flag;
# `--workflow-profile none` leaves it out). It holds one setting, for speed; nothing in it changes an output.
#
# Snakemake 9.27 re-runs its job selection on a timer of the rate limiter's timespan after every scheduling
# round, and every finished job starts one more such timer chain. At the default (100 jobs per 1 s), after
# the 320 LOS cells the main process held 236 timer threads and used 20-24 % of a core, and FlowMo-WM's
# 2-thread training step took 0.39 s against 0.231 s alone (docs/performance.md, "Snakemake's scheduler and
# the two cores"). At 1000 jobs per 10 s (the same rate) the chains wake a tenth as often: 5.6 % of a core during
# the default run's trainings, 0.32 s a step. The cost: a run waits up to 10 s for its last timer to exit.
max-jobs-per-timespan: "1000/10s"
