# Workflow profile: Snakemake reads it on every run of this workflow (`snakemake --cores 2 all` needs no flag;
# `--workflow-profile none` leaves it out). It holds one setting, for speed; nothing in it changes an output.
#
# Snakemake 9.27 re-runs its job selection on a timer of the rate limiter's timespan after every scheduling
# round, and every finished job starts one more such timer chain. At the default (100 jobs per 1 s), after
# the 320 LOS cells the main process held 326 timer threads and used 30 % of a core; beside a 2-thread
# training job that background load made each step 1.5 times slower (README, "Snakemake's scheduler and the
# two cores"). At 1000 jobs per 10 s (the same rate) the chains wake a tenth as often: 2.6 % of a core.
# The cost: a run waits up to 10 s for its last timer before it exits.
max-jobs-per-timespan: "1000/10s"
