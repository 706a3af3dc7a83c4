"""The claims check: every quantitative claim of the paper, how well this run reproduces it and how sure it is
(``results/claims.csv``, ``results/claims.md``).

Its parts: ``evidence`` (every input, read and checked once, and the bootstrap resamples), ``catalogue`` (the
claims, one row each), ``verdicts`` (tolerances, protocols and the verdict of a claim) and ``report`` (the
judged claims as CSV and Markdown).

One row of ``claims()`` per claim, naming its source file and its statistic. A claim has an *effect*, a signed
quantity that is positive where the paper's direction holds (FlowMo-WM's margin over the closest model, an
ablation's rise in error, a probe's R^2 above near zero), and *values*, the paper's numbers it is judged
against. Its verdict (``verdict``):

* **reproduced**: the effect's 95 % interval lies above zero, and every value is within its tolerance
  (``TOLERANCES``) of the paper's;
* **direction**: the effect is significant, but a value lies outside its tolerance, or the run's protocol for
  the claim is not the paper's (``PROTOCOLS``), so its values are not comparable;
* **direction, magnitude not reproduced**: the effect is significant and the run's protocol is the paper's,
  but a value lies *far* outside its tolerance: its whole interval misses the band of ``far`` times the
  tolerance (``TOLERANCES``). The summary lines count it apart from both *reproduced* and *direction*;
* **inconclusive**: the effect's interval spans zero;
* **contradicted**: the interval lies below zero: significant the other way.

A claim whose direction is decided by a permutation test (the flow sensitivity: ``Claim.test``) reads the
test's one-sided p values in place of the interval: significant where the one in the paper's direction is
below 2.5 %, contradicted where the other one is. A claim with a *positive control* (the probes' "not
decodable": ``Claim.control``) is inconclusive wherever its control fails, whatever its effect.

Each row also reports its *magnitude*: *within* (every value within tolerance), *outside*, *far outside*, or
*not comparable* (the protocol is not the paper's; empty for a claim without values).

A claim without a direction (a Table 1 entry, a count, a parameter count) is a value alone: reproduced within
tolerance; contradicted where its whole interval lies outside the tolerance band; inconclusive otherwise; and
*not comparable* where the run's protocol for it is not the paper's.

Intervals: a paired bootstrap over test episodes for prediction and ablations (every model and context meets
the same windows: one resample serves all), the probes' own bootstrap over held-out episodes, and for planning
a bootstrap over the shared episodes, stratified by cell and paired across methods (every method meets the
same episodes), with exact McNemar tests for each pair the paper ranks and Wilson intervals on success rates.
``eval.bootstrap`` resamples, seeded from the master seed. With several training seeds (``train.seeds``) each
bootstrap is two-level: seeds, then episodes within a seed (``Evidence``).
"""

