"""Every quantitative claim of the paper, one row each: its source, statistic, protocol, effect and values
(``flowmo.claims``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from flowmo.claims.verdicts import NEAR_ZERO, POSITIVE_CONTROL, Value
from flowmo.names import BOATS, LABELS, LOS_METHODS, PAPER_METHODS, PAPER_MODELS
from flowmo.paper import values as P
from flowmo.plan.calibration import fitted_entries
from flowmo.stats import Boot, Est, gain_pct, least, most


@dataclass(frozen=True)
class Claim:
    id: str
    group: str
    text: str
    source: str
    statistic: str
    protocol: str
    effect: Callable | None = None   # Evidence -> Boot or Est, positive where the claim's direction holds
    values: Callable = lambda ev: []  # Evidence -> [Value]
    note: Callable = lambda ev: ""    # Evidence -> str: what else a reader needs (pairwise tests)
    test: Callable | None = None     # Evidence -> (p in the claim's direction, p against it): decides in place
    #                                  of the effect's interval (a permutation test)
    control: Callable | None = None  # Evidence -> (held?, why): a positive control the verdict needs
    fitted: bool = False             # a value a calibration fitted to the paper's: never counted as reproduced


PRED, ABL, PROBES, PLAN = ("results/eval/errors/{model}.npz", "results/eval/errors/ablation.npz",
                           "results/eval/probes.csv", "results/plan/episodes.csv")
PAIRED = "paired bootstrap over test episodes"
PLAN_BOOT = "bootstrap over the shared episodes (stratified by cell, paired across methods)"
QUANTITIES = tuple(q for q, _ in P.TABLE1_QUANTITIES)
FITTED_NOTE = ("fitted: the LOS search of PROTOCOL 15 calibrated the controllers' unstated details against this "
               "entry, so a value within tolerance is not evidence that it reproduces")
_Q_KIND = {"success_pct": "success", "final_distance": "distance", "energy": "energy", "steps": "steps"}
_Q_LABEL = {"success_pct": "success %", "final_distance": "final distance", "energy": "energy", "steps": "steps"}


def _lowest(key: str, text: str, gain: bool) -> Claim:
    def values(ev):
        out = [Value(f"FlowMo-WM {key}", ev.pred("flowmo", key).est(), P.PREDICTION[key], "prediction")]
        closest = least(*(ev.pred(m, key) for m in PAPER_MODELS[1:]))
        if gain:
            out.append(Value("gain over the closest [%]", gain_pct(ev.pred("flowmo", key), closest).est(),
                             P.GAIN_PCT[key], "prediction"))
        else:
            out.append(Value(f"closest comparison model's {key}", closest.est(), P.CLOSEST[key][1], "prediction"))
        return out

    return Claim(f"lowest_{key.replace('@', '')}", "Prediction", text, PRED,
                 f"{PAIRED}: the closest comparison model's {key} minus FlowMo-WM's", "learned",
                 lambda ev: ev.margin(key, "flowmo", PAPER_MODELS), values)


def _heading_trend() -> Claim:
    """The heading metric's trend beyond h = 60: FlowMo-WM lowest at h = 20 as at h = 60, and over the horizon."""
    def effect(ev):
        over = least(*(ev.pred_over_horizon(m, "heading") for m in PAPER_MODELS[1:])) - ev.pred_over_horizon("flowmo",
                                                                                                          "heading")
        return least(ev.margin("heading@20", "flowmo", PAPER_MODELS), over)

    return Claim("heading_trend_whole_horizon", "Prediction",
                 "the heading metric follows the position trend over the horizon: FlowMo-WM's heading error is the "
                 "lowest at h = 20 and averaged over h = 1..H", PRED,
                 f"{PAIRED}: the smaller of the closest comparison model's margin at heading@20 and averaged over "
                 "the horizon", "learned", effect)


def _closest(key: str) -> Claim:
    name, paper = P.CLOSEST[key]
    return Claim(f"closest_{key.replace('@', '')}_{name}", "Prediction",
                 f"{LABELS[name]} is the closest comparison model at {key}", PRED,
                 f"{PAIRED}: the next comparison model's {key} minus {LABELS[name]}'s", "learned",
                 lambda ev: ev.margin(key, name, PAPER_MODELS[1:]),
                 lambda ev: [Value(f"{LABELS[name]} {key}", ev.pred(name, key).est(), paper, "prediction")])


def _ablation(cid: str, text: str, worse: str, than: str, h: int, value: bool) -> Claim:
    return Claim(cid, "Context ablation", text, ABL, f"{PAIRED}: pos@{h} with {worse} minus with {than} context",
                 "learned", lambda ev: ev.ctx(worse, h) - ev.ctx(than, h),
                 (lambda ev: [Value(f"pos@{h}, {worse} context", ev.ctx(worse, h).est(), P.ABLATION[(worse, h)],
                                    "ablation")]) if value else (lambda ev: []))


def _momentum_control(features: str) -> Callable:
    """The positive control of a "not decodable" probe: the same features decode momentum (``POSITIVE_CONTROL``)."""
    def control(ev):
        r = ev.probes[("flowmo", features, "momentum")]
        held = bool(r.lo > POSITIVE_CONTROL)
        return held, (f"positive control: momentum R^2 from the same features {r.text()}, "
                      f"{'above' if held else 'not above'} {POSITIVE_CONTROL}")
    return control


def _probe(target: str, decodable: bool, features: str = "z+c") -> Claim:
    def effect(ev):
        r = ev.probes[("flowmo", features, target)]
        return Est(r.value - NEAR_ZERO, r.lo - NEAR_ZERO, r.hi - NEAR_ZERO) if decodable else \
            Est(NEAR_ZERO - r.value, NEAR_ZERO - r.hi, NEAR_ZERO - r.lo)

    name, tag = target.replace("_", " "), "" if features == "z+c" else "_c"
    where = "[z, c]" if features == "z+c" else "context c alone"
    stat = f"R^2 {'above' if decodable else 'below'} {NEAR_ZERO} on held-out episodes (bootstrap over them)"
    if not decodable:
        stat += f", where the same features' momentum R^2 lies above {POSITIVE_CONTROL} (positive control)"
    control = None if decodable else _momentum_control(features)
    return Claim(f"{target}_{'decodable' if decodable else 'near_zero'}{tag}", "Probes",
                 f"{name} is {'linearly decodable' if decodable else 'near zero (linear R^2 below 0.1)'} "
                 f"from FlowMo-WM's {where}", PROBES, stat, "learned", effect,
                 (lambda ev: [Value("R^2", ev.probes[("flowmo", features, target)], P.PROBE_MOMENTUM_R2, "r2")])
                 if decodable else (lambda ev: []),
                 note=(lambda ev: control(ev)[1]) if control else (lambda ev: ""), control=control)


def _best_learned() -> Claim:
    """FlowMo-WM the best learned planner over both boats (per boat: Table 1's bold success marks)."""
    def values(ev):
        out = []
        for m in PAPER_MODELS:
            out.append(Value(f"{LABELS[m]} success % (both boats)", ev.success_rate(m), P.PLAN_SUCCESS_PCT[m],
                             "success"))
        return out

    return Claim("best_learned_planner_both", "Planning",
                 "FlowMo-WM has the highest success among learned planners (both boats)", PLAN,
                 f"{PLAN_BOOT}: FlowMo-WM's success minus the best other learned planner's, in points", "planning",
                 lambda ev: ev.success_both("flowmo") - most(*(ev.success_both(m) for m in PAPER_MODELS[1:])), values,
                 lambda ev: "; ".join(ev.mcnemar("flowmo", m, b) for b in BOATS for m in PAPER_MODELS[1:]))


def _flow_sensitive(m: str) -> Claim:
    def note(ev):
        t = ev.flow_tests(m)
        sd = ", ".join(f"{b} {np.sign(v) * np.sqrt(abs(v)):.1f}" for b, v in
                       (("twin", 1e4 * t["boats"]["a"]), ("triangle", 1e4 * t["boats"]["b"])))
        return (f"permutation p = {t['boats']['p_greater']:.3g} (twin above triangle), {t['boats']['p_less']:.3g} "
                f"(below); between-family s.d. of success, noise removed (signed): {sd} points; family effect "
                f"(families permuted within task): " + ", ".join(f"{b} p = {t[b]['p']:.3g}" for b in BOATS) +
                "; failure range (max - min), for reference: " +
                ", ".join(f"{b} {ev.flow_spread(m, b).est().text('{:.1f}')}" for b in BOATS))

    def test(ev):
        t = ev.flow_tests(m)["boats"]
        return t["p_greater"], t["p_less"]

    return Claim(f"flow_sensitive_{m}", "Planning",
                 f"the twin boat is more flow-sensitive than the triangle under {LABELS[m]} (\"consistently\")",
                 PLAN, "twin minus triangle between-family variance of success [points^2], binomial noise removed "
                       "(bootstrap over each boat's episodes, stratified by cell); verdict from a permutation test "
                       "of the boat labels within each (task, family) cell",
                 "planning" if m in PAPER_MODELS else "los",
                 lambda ev: ev.flow_variance(m, "twin") - ev.flow_variance(m, "triangle"), note=note, test=test)


def _table1(m: str, b: str, q: str) -> Claim:
    def value(ev):
        if q == "success_pct":
            ours = ev.success_rate(m, (b,))
        else:
            ours = ev.quantity(m, b, q).est()
        return [Value(f"{LABELS[m]}, {b}, {_Q_LABEL[q]}", ours, P.TABLE1[(m, b)][QUANTITIES.index(q)], _Q_KIND[q])]

    fitted = (m, b, q) in fitted_entries()
    return Claim(f"table1_{m}_{b}_{q}", "Table 1", f"Table 1: {LABELS[m]}, {b}, {_Q_LABEL[q]}", PLAN,
                 "Wilson interval" if q == "success_pct" else f"{PLAN_BOOT} of the mean",
                 "planning" if m in PAPER_MODELS else "los", values=value, fitted=fitted,
                 note=(lambda ev: FITTED_NOTE) if fitted else (lambda ev: ""))


def _bold(block: tuple, b: str, q: str, better: str) -> Claim | None:
    """Table 1's bold entry of one block and column: the paper's best there beats the block's others."""
    col = QUANTITIES.index(q)
    paper = {m: P.TABLE1[(m, b)][col] for m in block}
    best = (max if better == "higher" else min)(paper.values())
    bold = [m for m in block if paper[m] == best]
    if len(bold) != 1:
        return None  # a tie in the paper (the triangle LOS successes): no order to check, only the entries
    top = bold[0]
    sign = 1 if better == "higher" else -1

    def effect(ev):
        mine, others = ev.quantity(top, b, q), [ev.quantity(m, b, q) for m in block if m != top]
        gaps = [Boot(sign * (mine.point - o.point), sign * (mine.boot - o.boot)) for o in others]
        return least(*gaps)

    kind = "learned" if block == PAPER_MODELS else "LOS"
    others = [m for m in block if m != top]
    return Claim(f"bold_{'learned' if block == PAPER_MODELS else 'los'}_{b}_{q}", "Table 1",
                 f"Table 1 bold: {LABELS[top]} has the {'highest' if sign > 0 else 'lowest'} {_Q_LABEL[q]} of the "
                 f"{kind} block ({b})", PLAN, f"{PLAN_BOOT}: {LABELS[top]}'s margin over the block's next best",
                 "planning" if block == PAPER_MODELS else "los", effect,
                 note=(lambda ev: "; ".join(ev.mcnemar(top, m, b) for m in others)) if q == "success_pct"
                 else (lambda ev: ""))


def _strength_claims() -> list[Claim]:
    """The Discussion's "when the ambient flow magnitude exceeds the vehicle's effective control authority,
    planning can fail even with accurate prediction": failure rises with flow strength relative to the boat's
    authority under every method, and more steeply for the underactuated twin."""
    source = "results/plan/flow_strength.csv, results/plan/episodes.csv"

    def slopes(ev):
        return "; ".join(f"{LABELS[m]}: twin {ev.strength_slope(m, ('twin',)).est().text('{:.1f}')}, triangle "
                         f"{ev.strength_slope(m, ('triangle',)).est().text('{:.1f}')}" for m in PAPER_METHODS)

    def strongest(ev):
        parts = []
        for b in BOATS:
            top = ev.ceiling_strongest(b)
            if top is not None:
                label, k, n, est = top
                parts.append(f"{b}: slope {ev.ceiling_slope(b).est().text('{:.1f}')} points per 0.1; strongest bin "
                             f"({label}): {est.text('{:.1f}')} % failed ({k} of {n})")
        return "the planner's ceiling, " + "; ".join(parts) if parts else "no episodes of the planner's ceiling"

    def failing_at_strongest(ev):
        top = ev.ceiling_strongest("twin")
        return (top is not None and top[3].lo > 0), strongest(ev)

    return [
        Claim("ceiling_strength_raises_failure_twin", "Discussion",
              "with accurate prediction, planning fails more often as the flow grows stronger on the twin, and fails "
              "in its strongest bin (this artifact's reading of the Discussion's \"planning can fail even with "
              "accurate prediction\": the shared planner over the true simulator, perfect prediction)",
              "results/plan/flow_strength.csv, results/plan/ceiling_episodes.csv",
              "bootstrap over the ceiling's episodes (stratified by cell): its twin failure's least-squares slope "
              "against strength, in points per 0.1; and its failure in the strongest bin it reaches, whose 95 % "
              "Wilson interval must lie above zero", "ceiling", lambda ev: ev.ceiling_slope("twin"),
              note=strongest, control=failing_at_strongest),
        Claim("strength_raises_failure", "Discussion",
              "failure rises with the flow's strength relative to the boat's authority, under every method (this "
              "artifact's stronger reading of the Discussion, not its sentence)", source,
              f"{PLAN_BOOT}: the smallest over the eight methods of failure's least-squares slope against "
              "strength (peak flow / top speed), both boats' episodes, in points per 0.1", "planning",
              lambda ev: least(*(ev.strength_slope(m) for m in PAPER_METHODS)),
              note=lambda ev: "slope per boat [points per 0.1]: " + slopes(ev)),
        Claim("strength_hurts_twin_most", "Discussion",
              "failure rises with flow strength more steeply for the twin than for the triangle", source,
              f"{PLAN_BOOT}: twin minus triangle slope of failure against strength, averaged over the eight "
              "methods, in points per 0.1", "planning",
              lambda ev: _mean_of([ev.strength_slope(m, ("twin",)) - ev.strength_slope(m, ("triangle",))
                                   for m in PAPER_METHODS])),
    ]


def _mean_of(stats: list[Boot]) -> Boot:
    """The mean of several statistics, replicate by replicate (NaN replicates drop out of the interval)."""
    return Boot(np.mean([s.point for s in stats]), np.mean([s.boot for s in stats], axis=0))


def _triangle_easier(ev) -> Boot:
    return least(*(ev.quantity(m, "triangle", "success_pct") - ev.quantity(m, "twin", "success_pct")
                   for m in PAPER_MODELS))


def claims() -> list[Claim]:
    """Every claim of the paper, one row each."""
    rows = [
        _lowest("pos@20", "FlowMo-WM has the lowest pos@20 of the four models, about 32 % below the closest", True),
        _lowest("pos@60", "FlowMo-WM has the lowest pos@60 of the four models, about 19 % below the closest", True),
        _lowest("heading@60", "the secondary heading metric follows the same trend: FlowMo-WM's heading@60 is "
                              "the lowest", False),
        _heading_trend(),
        _closest("pos@20"), _closest("pos@60"),
        _ablation("zero_raises_pos20", "zeroing the context raises pos@20", "zero", "inferred", 20, True),
        _ablation("zero_raises_pos60", "zeroing the context raises pos@60", "zero", "inferred", 60, True),
        _ablation("shuffled_raises_pos20", "shuffling the context raises pos@20", "shuffled", "inferred", 20, False),
        _ablation("shuffled_raises_pos60", "shuffling the context raises pos@60", "shuffled", "inferred", 60, False),
        _ablation("shuffled_worst_pos20", "shuffled context raises pos@20 further than zero context", "shuffled",
                  "zero", 20, True),
        _ablation("shuffled_worst_pos60", "shuffled context raises pos@60 further than zero context", "shuffled",
                  "zero", 60, True),
        _probe("momentum", True), _probe("local_flow", False), _probe("drift", False),
        _probe("local_flow", False, "c"), _probe("drift", False, "c"),
        _best_learned(),
        Claim("learned_better_on_triangle", "Planning",
              "every learned planner succeeds more often on the triangle than on the twin", PLAN,
              f"{PLAN_BOOT}: the smallest triangle-minus-twin success difference over the four, in points",
              "planning", _triangle_easier),
        *(_flow_sensitive(m) for m in PAPER_METHODS),
        *_strength_claims(),
        Claim("params_matched", "Protocol", "the four models' parameter counts are the paper's (closely matched)",
              "results/tables/params.csv", "counted from the built models", "params",
              values=lambda ev: [Value(f"{LABELS[m]} parameters", Est(*(ev.params[m][0],) * 3), ev.params[m][1],
                                       "params") for m in PAPER_MODELS]),
        Claim("protocol_counts", "Protocol", "the dataset, window and episode counts are the paper's",
              "results/data/*/manifest.json, results/plan/episodes.csv", "counted from the run's data", "counts",
              values=lambda ev: [Value(k.replace("_", " "), Est(*(float(v),) * 3), P.COUNTS[k], "count")
                                 for k, v in ev.counts().items()]),
    ]
    rows += [_table1(m, b, q) for m in PAPER_METHODS for b in BOATS for q, _ in P.TABLE1_QUANTITIES]
    rows += [c for block in (PAPER_MODELS, LOS_METHODS) for b in BOATS for q, better in P.TABLE1_QUANTITIES
             if (c := _bold(block, b, q, better)) is not None]
    return rows
