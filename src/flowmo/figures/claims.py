"""The claims check: each quantitative claim of the paper, its value there, the reproduced value, and
whether the claim's direction holds in this run (``results/claims.csv`` and ``results/claims.md``).

A claim's *direction* is what the text asserts (FlowMo-WM lowest, an ablation raising the error, a probe
near zero); the paper's exact values come from its 16,384-window, 50-episode-per-cell protocol and are not
expected at reduced profiles.
"""

from __future__ import annotations

from flowmo.figures.common import LABELS, MODELS
from flowmo.figures.numbers import collect
from flowmo.io import atomic_write_text, write_csv

#: Paper values (flowmo-wm.tex).
PAPER = {
    "pos@20": {"flowmo": 0.151, "closest": 0.223}, "pos@60": {"flowmo": 0.344, "closest": 0.426},
    "heading@60": {"flowmo": 0.110, "closest": 0.122},
    "gain20": 32, "gain60": 19,
    "zero20": 0.441, "zero60": 0.840, "shuffled20": 0.563, "shuffled60": 1.100,
    "momentum": 0.667, "twin": 97.5, "triangle": 99.5, "flowmo_pct": 98.5,
    "params_spread": 100 * (667_780 - 663_964) / 663_964,
}
NEAR_ZERO = 0.1  # a probe R^2 below this: "near-zero linear R^2"


def check(v: dict) -> list[dict]:
    rows = []

    def add(cid, claim, paper, reproduced, holds, source):
        rows.append({"id": cid, "claim": claim, "paper": paper, "reproduced": reproduced,
                     "holds": "yes" if holds else "no", "source": source})

    pred = "results/eval/prediction_summary.csv"
    for k, label in (("pos@20", "pos@20"), ("pos@60", "pos@60"), ("heading@60", "heading@60")):
        others = {m: v[f"{k}:{m}"] for m in MODELS if m != "flowmo"}
        c = v[f"{k}:closest"]
        add(f"lowest_{k.replace('@', '')}", f"FlowMo-WM has the lowest {label} of the four models",
            f"{PAPER[k]['flowmo']:.3f} vs {PAPER[k]['closest']:.3f}",
            f"{v[f'{k}:flowmo']:.3f} vs {others[c]:.3f} ({LABELS[c]})", v[f"{k}:flowmo"] < min(others.values()), pred)
    for h, g in ((20, "gain20"), (60, "gain60")):
        gain = v[f"pos@{h}:gain_pct"]
        add(f"gain_pos{h}", f"FlowMo-WM's pos@{h} is lower than the closest comparison model's (percent gain)",
            f"{PAPER[g]}%", f"{gain:.1f}%", gain > 0, pred)
    abl = "results/eval/ablation.csv"
    for c in ("zero", "shuffled"):
        for h in (20, 60):
            add(f"{c}_raises_pos{h}", f"{c} context raises FlowMo-WM's pos@{h} over the inferred context",
                f"{PAPER[f'{c}{h}']:.3f} > {PAPER['pos@20' if h == 20 else 'pos@60']['flowmo']:.3f}",
                f"{v[f'ablation:{c}:pos@{h}']:.3f} vs {v[f'ablation:inferred:pos@{h}']:.3f}",
                v[f"ablation:{c}:pos@{h}"] > v[f"ablation:inferred:pos@{h}"], abl)
    for h in (20, 60):
        add(f"shuffled_worst_pos{h}", f"shuffled context is worse than zero context at pos@{h}",
            f"{PAPER[f'shuffled{h}']:.3f} > {PAPER[f'zero{h}']:.3f}",
            f"{v[f'ablation:shuffled:pos@{h}']:.3f} vs {v[f'ablation:zero:pos@{h}']:.3f}",
            v[f"ablation:shuffled:pos@{h}"] > v[f"ablation:zero:pos@{h}"], abl)
    pr = "results/eval/probes.csv"
    mom, lf, dr = (v[f"probe:flowmo:z+c:{t}"] for t in ("momentum", "local_flow", "drift"))
    add("momentum_decodable", "momentum is linearly decodable from [z, c] (R^2 well above the flow targets')",
        f"R^2 = {PAPER['momentum']:.3f}", f"R^2 = {mom:.3f}", mom > max(lf, dr) and mom > NEAR_ZERO, pr)
    add("local_flow_near_zero", f"local flow has near-zero linear R^2 from [z, c] (below {NEAR_ZERO})",
        "near zero", f"R^2 = {lf:.3f}", lf < NEAR_ZERO, pr)
    add("drift_near_zero", f"episode drift has near-zero linear R^2 from [z, c] (below {NEAR_ZERO})",
        "near zero", f"R^2 = {dr:.3f}", dr < NEAR_ZERO, pr)
    ps = "results/plan/summary.csv"
    for b in ("twin", "triangle"):
        mine = v.get(f"plan:flowmo:{b}:success_pct", float("nan"))
        others = {m: v[f"plan:{m}:{b}:success_pct"] for m in MODELS[1:] if f"plan:{m}:{b}:success_pct" in v}
        best = max(others, key=others.get) if others else None
        add(f"best_learned_planner_{b}", f"FlowMo-WM has the highest success among learned planners ({b})",
            f"{PAPER[b]:.1f}%", f"{mine:.1f}% vs {others[best]:.1f}% ({LABELS[best]})" if best else f"{mine:.1f}%",
            bool(others) and mine > max(others.values()), ps)
    overall = {m: v[f"plan:{m}:success_pct"] for m in MODELS if f"plan:{m}:success_pct" in v}
    add("best_learned_planner", "FlowMo-WM has the highest success among learned planners (both boats)",
        f"{PAPER['flowmo_pct']:.1f}% (3940/4000)",
        f"{overall['flowmo']:.1f}% ({v['plan:flowmo:successes']}/{v['plan:flowmo:episodes']})",
        all(overall["flowmo"] > x for m, x in overall.items() if m != "flowmo"), ps)
    add("twin_more_flow_sensitive", "the twin boat is more flow-sensitive than the triangle (mean over methods "
        "of the max - min failure % across flow families)", "twin > triangle",
        f"{v['plan:twin:flow_spread']:.1f} vs {v['plan:triangle:flow_spread']:.1f} points",
        v["plan:twin:flow_spread"] > v["plan:triangle:flow_spread"], ps)
    add("params_matched", "parameter counts are matched (spread within 1% of the smallest)",
        f"{PAPER['params_spread']:.2f}%", f"{v['params:spread_pct']:.2f}%", v["params:spread_pct"] < 1.0,
        "results/tables/params.csv")
    return rows


COLUMNS = ("id", "claim", "paper", "reproduced", "holds", "source")


def summary_line(rows) -> str:
    held = sum(r["holds"] == "yes" for r in rows)
    return f"Claims check: {held}/{len(rows)} of the paper's claims hold in direction (results/claims.md)"


def write_claims(csv, md, **inputs) -> str:
    """Check every claim against the results ``inputs``; write the ``csv`` and ``md`` reports, return the
    summary line."""
    rows = check(collect(**inputs))
    write_csv(csv, COLUMNS, [[r[c] for c in COLUMNS] for r in rows])
    line = summary_line(rows)
    lines = [f"# {line}", "", "| claim | paper | reproduced | holds | source |", "|---|---|---|---|---|"]
    lines += [f"| {r['claim']} | {r['paper']} | {r['reproduced']} | {r['holds']} | `{r['source']}` |" for r in rows]
    atomic_write_text(md, "\n".join(lines) + "\n")
    return line
