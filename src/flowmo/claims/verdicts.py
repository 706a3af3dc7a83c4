"""The claims' verdicts: the tolerance of each kind of value, the config paths a claim's protocol takes, and
how a claim's effect, values and protocol make its verdict (``flowmo.claims``)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from flowmo.config import REPO_ROOT, load
from flowmo.stats import Est

#: Tolerance of each kind of value: (tolerance, relative?, far, why). ``far``: how many tolerances away a value
#: must lie, its whole interval beyond them, for its magnitude to be "far outside" (a significant effect then
#: reads "direction, magnitude not reproduced" at a comparable profile); the reason for each follows its ";".
TOLERANCES = {
    "prediction": (0.25, True, 2.0, "errors of a retrained model vary with seed and hardware; a quarter keeps the "
                                    "paper's ordering gaps (15-30 %) distinguishable; far at half the paper's "
                                    "value: twice what seed and hardware were seen to move an error (one commit "
                                    "on two machines: pos@60 1.165 and 1.274 m, 9 %)"),
    "ablation": (0.25, True, 2.0, "as for prediction: the same model's errors under another context; far as for "
                                  "prediction"),
    "r2": (0.15, False, 2.0, "R^2 is bounded and compared absolutely; 0.15 separates 'substantial' from 'near "
                             "zero'; far at 0.3: a probe that far from the paper's R^2 decodes a different share "
                             "of the target, not the same share with noise"),
    "success": (5.0, False, 3.0, "points: about twice the 95 % Wilson half-width at the paper's 2,000 episodes; "
                                 "far at 15 points: beyond what the planner's sampling moved a method's success "
                                 "at a fixed budget (the ceiling runs, PROTOCOL 16)"),
    "distance": (0.25, True, 2.0, "final distance mixes near-goal and failed episodes, so it moves more than "
                                  "success; far at half the paper's value"),
    "energy": (0.30, True, 2.0, "energy is sum ||a||^2, quadratic in the commands: the noisiest of the four "
                                "columns; far at 60 % of the paper's value"),
    "steps": (0.20, True, 2.0, "steps to success are bounded by the step limit and vary less than energy; far at "
                               "40 %"),
    "params": (0.001, True, 10.0, "the architectures are specified: counts must agree to 0.1 %; far at 1 %: a "
                                  "different architecture, not a rounding"),
    "count": (0.0, False, 1.0, "protocol counts are exact; any difference is far"),
}
#: The config paths on which a claim's value depends (sample sizes aside): its values are comparable with the
#: paper's only where the run's config equals the paper profile's on all of them.
_LEARNED = ("sim", "data", "render", "windows", "models", "train.steps", "train.batch", "train.pool", "train.lr",
            "train.warmup", "train.decay", "train.weight_decay", "train.grad_clip", "train.loss")
PROTOCOLS = {
    "learned": _LEARNED,
    "planning": (*_LEARNED, "plan.tasks", "plan.flows", "plan.planner", "plan.overrides"),
    "los": ("sim", "plan.tasks", "plan.flows"),
    "ceiling": ("sim", "plan.tasks", "plan.flows", "plan.planner", "plan.overrides"),
    "params": ("models",),
    "counts": ("data", "windows", "train.pool", "eval.windows", "plan.episodes", "plan.tasks", "plan.flows"),
}
PROFILES = {"default": ("config/config.yaml",), "paper": ("config/config.yaml", "config/paper.yaml"),
            "test": ("config/config.yaml", "config/test.yaml")}
NEAR_ZERO = 0.1  # a probe R^2 below this is "near-zero"
#: A "not decodable" probe is informative only where the same features decode momentum: the momentum probe's
#: R^2 interval must lie above this floor, the same line that calls a flow probe near zero, so that the two
#: intervals sit on either side of it (else an untrained model, which decodes nothing, would pass).
POSITIVE_CONTROL = NEAR_ZERO
ALPHA = 0.025  # one-sided level of a permutation test's verdict: two-sided 5 %, as the 95 % intervals
MAGNITUDE_FAR = "direction, magnitude not reproduced"
#: A Table 1 entry that a calibration fitted to the paper's value (``flowmo.plan.calibration.fitted_entries``)
#: and that lands within tolerance: "fitted", never "reproduced". One outside it keeps its verdict.
FITTED = "fitted"
VERDICTS = ("reproduced", FITTED, "direction", MAGNITUDE_FAR, "inconclusive", "contradicted", "not comparable")
#: What "comparable" means: the run's config equals ``config/paper.yaml`` on a claim's paths: the paper's
#: protocol as this artifact implements it, which makes these choices in every profile (paper/PROTOCOL.md).
ARTIFACT_CHOICES = (
    ("GroupNorm after each encoder convolution", 9),
    ("positions standardized in the loss by 2.887 m", 10),
    ("the hull drawn with a red heading mark", 7),
    ("iCEM-style sampling: coloured noise and elites carried between rounds", 16),
    ("station keeping held for 30 steps", 12),
)


def choices_sentence() -> str:
    """One sentence: what "comparable" means, and the artifact's own choices in every profile."""
    listed = "; ".join(f"{c} (PROTOCOL {n})" for c, n in ARTIFACT_CHOICES)
    return ("Comparable means the paper's protocol as this artifact implements it (config/paper.yaml), not the "
            f"paper's exact protocol: every profile makes these choices of its own: {listed}.")


@dataclass(frozen=True)
class Value:
    """One of the paper's numbers against ours."""

    label: str
    ours: Est
    paper: float
    kind: str

    def band(self, times: float = 1.0) -> tuple[float, float]:
        """The tolerance band around the paper's value (``times`` tolerances wide on each side)."""
        tol, relative, _, _ = TOLERANCES[self.kind]
        half = times * (tol * abs(self.paper) if relative else tol)
        return self.paper - half, self.paper + half

    def within(self) -> bool:
        lo, hi = self.band()
        return bool(np.isfinite(self.ours.value) and lo - 1e-9 <= self.ours.value <= hi + 1e-9)

    def outside(self, times: float = 1.0) -> bool:
        """Significantly outside the tolerance: the whole interval misses the band (``times`` tolerances)."""
        lo, hi = self.band(times)
        return bool(np.isfinite(self.ours.lo) and (self.ours.hi < lo - 1e-9 or self.ours.lo > hi + 1e-9))

    def far(self) -> bool:
        """Far outside: the whole interval misses the band of ``far`` tolerances (any miss, for exact kinds)."""
        tol, _, times, _ = TOLERANCES[self.kind]
        return self.outside(times) if tol > 0 else not self.within()


def _get(cfg: dict, path: str):
    node = cfg
    for k in path.split("."):
        node = node[k]
    return node


def comparable(cfg: dict, paper_cfg: dict, protocol: str) -> bool:
    """Whether the run's config is the paper profile's on every path of ``protocol``."""
    return all(_get(cfg, p) == _get(paper_cfg, p) for p in PROTOCOLS[protocol])


@cache
def profile_config(name: str) -> dict:
    """The checkout's profile ``name`` (one of ``PROFILES``), read and validated once per process; callers
    read it and never change it."""
    return load([REPO_ROOT / f for f in PROFILES[name]])


def profile_name(cfg: dict) -> str:
    paths = sorted({p for ps in PROTOCOLS.values() for p in ps})
    for name in PROFILES:
        ref = profile_config(name)
        if all(_get(cfg, p) == _get(ref, p) for p in paths):
            return name
    return "custom"


def magnitude(values: list[Value], is_comparable: bool) -> str:
    """How a claim's values sit against the paper's: within, outside, far outside, or not comparable."""
    if not values:
        return ""
    if not is_comparable:
        return "not comparable"
    if all(v.within() for v in values):
        return "within"
    return "far outside" if any(v.far() for v in values) else "outside"


def verdict(effect: Est | None, values: list[Value], is_comparable: bool, test=None, control=(True, ""),
            fitted: bool = False) -> str:
    """A claim's verdict from its effect's interval (or its permutation ``test``'s one-sided p values), its
    values and whether the run's protocol for it is the paper's; ``control``: its positive control's outcome;
    ``fitted``: its values were calibrated against the paper's (``FITTED`` in place of "reproduced")."""
    got = _verdict(effect, values, is_comparable, test, control)
    return FITTED if fitted and got == "reproduced" else got


def _verdict(effect, values, is_comparable, test, control) -> str:
    if effect is not None or test is not None:
        if test is not None:
            p_for, p_against = test
            against, significant = p_against < ALPHA, p_for < ALPHA
        else:
            against, significant = effect.hi < 0, effect.lo > 0
        if against:
            return "contradicted"
        if not significant or not control[0]:
            return "inconclusive"
        size = magnitude(values, is_comparable)
        if size in ("", "within"):
            return "reproduced" if is_comparable else "direction"
        return MAGNITUDE_FAR if size == "far outside" else "direction"
    if not is_comparable:
        return "not comparable"
    if all(v.within() for v in values):
        return "reproduced"
    return "contradicted" if any(v.outside() for v in values) else "inconclusive"


def _fmt(x: float) -> str:
    """A paper value or tolerance bound: thousands separated, else four significant digits."""
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.4g}"


def distance(v: Value) -> str:
    """How far our value lies from the paper's: the difference (points for success, the value's unit else) and,
    for a relative kind, its share of the paper's value."""
    if not np.isfinite(v.ours.value):
        return "no value"
    d = v.ours.value - v.paper
    _, relative, _, _ = TOLERANCES[v.kind]
    unit = " points" if v.kind == "success" else ""
    fmt = "{:+,.0f}" if v.kind in ("count", "params") else ("{:+.1f}" if v.kind in ("success", "energy", "steps")
                                                             else "{:+.3f}")
    text = fmt.format(d) + unit
    if relative and v.paper != 0:
        text += f" ({100 * d / abs(v.paper):+.0f} %)"
    return text


def value_text(v: Value, is_comparable: bool) -> str:
    lo, hi = v.band()
    tol = "exact" if v.kind == "count" else f"[{_fmt(lo)}, {_fmt(hi)}]"
    mark = ("within" if v.within() else "outside") if is_comparable else "not comparable at this profile"
    fmt = "{:,.0f}" if v.kind in ("count", "params") else ("{:.1f}" if v.kind in ("success", "energy", "steps")
                                                            else "{:.3f}")
    return (f"{v.label}: {v.ours.text(fmt)} vs paper {_fmt(v.paper)}, {distance(v)} from it (tolerance {tol}: "
            f"{mark})")


def tally(rows, profile: str) -> list[str]:
    """The two summary lines (the text's claims; Table 1's entries and bold marks) from rows that carry a
    ``group``, a ``verdict`` and ``comparable`` (judged claims or ``claims.csv``'s rows)."""
    lines = []
    for title, part in (("Claims", [r for r in rows if r["group"] != "Table 1"]),
                        ("Table 1 entries and bold marks", [r for r in rows if r["group"] == "Table 1"])):
        counts = {v: sum(r["verdict"] == v for r in part) for v in VERDICTS}
        parts = ", ".join(f"{n} {v}" for v, n in counts.items() if n)
        n_nc = sum(r["comparable"] in (False, "no") for r in part)
        tail = f"; values not comparable at this profile for {n_nc}" if n_nc else ""
        lines.append(f"{title} (profile: {profile}): {parts}, of {len(part)}{tail}")
    return lines
