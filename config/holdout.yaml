# Held-out flow family overlay: the models train without one flow family and are evaluated on that family
# alone, beside the splits of ood.splits (paper: Discussion, "when the ... family is outside the training
# distribution, the inferred context may extrapolate poorly"; paper/PROTOCOL.md, section 23).
#   .venv/bin/snakemake --cores 2 ood --configfile config/holdout.yaml
# Run it in a checkout of its own (or with --directory elsewhere): its training split lacks the family, so its
# datasets and models are not the default run's, and it would replace them under results/. Not part of `all`.
# Its four trainings are the default's, 4,000 steps each: 136 job-minutes in the reference run on a 2-core AMD EPYC
# at 2.45 GHz (AVX2), at least PlaNet/RSSM's 74 minutes two at a time (reference/default/jobs.csv), then the
# evaluation outside the training distribution. At the 1,600 steps of before it took 13 min
# 53 s in all on a 2-core AMD EPYC (Zen 5, 2.6 GHz, AVX-512) on 2026-12-24 (docs/experiments.md, "Results log").
#
# The family held out: vortex, the one family whose flow is a single rotating core. Its nearest relatives in
# training (turbulent_patch's small eddies, double_gyre's cells) share rotation but not its scale or its
# one-centre structure, so it asks whether the inferred context extrapolates to a flow shape, not only to a
# range. Held out of data.flow_families, it is absent from the training and the test split alike.

data:
  flow_families:
    vortex: 0

ood:
  splits:
    held_out:                    # the held-out family alone, at the training ranges
      episodes: 240
      windows: 2048
      families: [vortex]
      flows: {}
    stronger:                    # the families of training only, so that each split changes one thing
      families: [uniform, double_gyre, source_sink, source_sink_pair, gradient, shear, turbulent_patch,
                 random_fourier]
    sharper:
      families: [source_sink, source_sink_pair, gradient, shear, turbulent_patch, random_fourier]
