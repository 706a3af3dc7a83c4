"""Every number the paper's text states, from the results files, as LaTeX macros (``paper/generated/numbers.tex``).

``collect`` reads prediction summary, ablation, probes, planning summary and parameter counts into one
flat dict of values; ``macros`` formats them as the text prints them; the claims check
(``flowmo.figures.claims``) reads the same dict.
"""

from __future__ import annotations

from flowmo.figures.ablation_table import values as ablation_values
from flowmo.figures.common import BOATS, LABELS, LOS_METHODS, MODELS, FigureError, read_csv
from flowmo.io import atomic_write_text


def collect(prediction_summary, ablation, probes, plan_summary, params) -> dict:
    v: dict = {}
    rows = read_csv(prediction_summary, ("model", "pos@20", "pos@60", "heading@60"))
    pred = {r["model"]: r for r in rows}
    missing = [m for m in MODELS if m not in pred]
    if missing:
        raise FigureError(f"{prediction_summary}: lacks model(s) {missing}")
    for m in MODELS:
        for k in ("pos@20", "pos@60", "heading@60"):
            v[f"{k}:{m}"] = float(pred[m][k])
    for k in ("pos@20", "pos@60", "heading@60"):
        others = {m: v[f"{k}:{m}"] for m in MODELS if m != "flowmo"}
        closest = min(others, key=others.get)
        v[f"{k}:closest"] = closest
        v[f"{k}:closest_value"] = others[closest]
        v[f"{k}:gain_pct"] = 100 * (1 - v[f"{k}:flowmo"] / others[closest])
    for (c, h), (mean, _, _) in ablation_values(ablation).items():
        v[f"ablation:{c}:pos@{h}"] = mean
    rows = read_csv(probes, ("model", "features", "target", "r2"))
    for r in rows:
        v[f"probe:{r['model']}:{r['features']}:{r['target']}"] = float(r["r2"])
    for t in ("momentum", "local_flow", "drift"):
        if f"probe:flowmo:z+c:{t}" not in v:
            raise FigureError(f"{probes}: lacks FlowMo-WM's [z, c] probe of {t}")
    rows = read_csv(plan_summary, ("method", "boat", "task", "flow", "episodes", "successes", "failure_pct"))
    agg = {(r["method"], r["boat"]): r for r in rows if r["task"] == "all" and r["flow"] == "all"}
    for m in (*MODELS, *LOS_METHODS):
        n = k = 0
        for b in BOATS:
            if (m, b) in agg:
                nb, kb = int(agg[(m, b)]["episodes"]), int(agg[(m, b)]["successes"])
                v[f"plan:{m}:{b}:episodes"], v[f"plan:{m}:{b}:successes"] = nb, kb
                v[f"plan:{m}:{b}:success_pct"] = 100 * kb / nb
                n, k = n + nb, k + kb
        if n:
            v[f"plan:{m}:episodes"], v[f"plan:{m}:successes"], v[f"plan:{m}:success_pct"] = n, k, 100 * k / n
    if "plan:flowmo:episodes" not in v:
        raise FigureError(f"{plan_summary}: lacks FlowMo-WM's aggregate planning rows")
    for b in BOATS:
        fails = {}
        for r in rows:
            if r["boat"] == b and r["task"] == "all" and r["flow"] != "all":
                fails.setdefault(r["method"], []).append(float(r["failure_pct"]))
        spreads = [max(f) - min(f) for f in fails.values() if f]
        means = [sum(f) / len(f) for f in fails.values() if f]
        v[f"plan:{b}:flow_spread"] = sum(spreads) / len(spreads) if spreads else float("nan")
        v[f"plan:{b}:mean_failure"] = sum(means) / len(means) if means else float("nan")
    rows = read_csv(params, ("model", "params", "paper_params"))
    for r in rows:
        v[f"params:{r['model']}"] = int(r["params"])
        v[f"paper_params:{r['model']}"] = int(r["paper_params"])
    counts = [v[f"params:{m}"] for m in MODELS if f"params:{m}" in v]
    v["params:spread_pct"] = 100 * (max(counts) - min(counts)) / min(counts)
    return v


_NAME = {"flowmo": "Flowmo", "lewm": "Lewm", "rssm": "Rssm", "tdmpc2": "Tdmpc", "pid_los": "PidLos",
         "noflow_los": "NoflowLos", "estimator_los": "EstimatorLos", "oracle_los": "OracleLos"}
_METRIC = {"pos@20": "PosTwenty", "pos@60": "PosSixty", "heading@60": "HeadingSixty"}


def macros(v: dict) -> dict:
    """{macro name: text} for numbers.tex (names are letters only, as LaTeX needs)."""
    out = {}
    for k, name in _METRIC.items():
        for m in MODELS:
            out[f"{name}{_NAME[m]}"] = f"{v[f'{k}:{m}']:.3f}"
        out[f"{name}Closest"] = f"{v[f'{k}:closest_value']:.3f}"
        out[f"{name}ClosestName"] = LABELS[v[f"{k}:closest"]]
        out[f"{name}Gain"] = f"{v[f'{k}:gain_pct']:.0f}"
    for c in ("inferred", "zero", "shuffled"):
        for h, name in ((20, "PosTwenty"), (60, "PosSixty")):
            out[f"Ablation{c.capitalize()}{name}"] = f"{v[f'ablation:{c}:pos@{h}']:.3f}"
    for t, name in (("momentum", "Momentum"), ("local_flow", "LocalFlow"), ("drift", "Drift")):
        out[f"ProbeZC{name}"] = f"{v[f'probe:flowmo:z+c:{t}']:.3f}"
    for m in (*MODELS, *LOS_METHODS):
        if f"plan:{m}:episodes" not in v:
            continue
        out[f"Plan{_NAME[m]}Successes"] = f"{v[f'plan:{m}:successes']:,}"
        out[f"Plan{_NAME[m]}Episodes"] = f"{v[f'plan:{m}:episodes']:,}"
        out[f"Plan{_NAME[m]}SuccessPct"] = f"{v[f'plan:{m}:success_pct']:.1f}"
        for b in BOATS:
            if f"plan:{m}:{b}:episodes" in v:
                out[f"Plan{_NAME[m]}{b.capitalize()}Successes"] = f"{v[f'plan:{m}:{b}:successes']:,}"
                out[f"Plan{_NAME[m]}{b.capitalize()}Episodes"] = f"{v[f'plan:{m}:{b}:episodes']:,}"
    others = sorted((v[f"plan:{m}:success_pct"] for m in MODELS[1:] if f"plan:{m}:success_pct" in v),
                    reverse=True)
    out["PlanOthersSuccessPct"] = ", ".join(f"{x:.1f}\\%" for x in others)
    for m in MODELS:
        if f"params:{m}" in v:
            out[f"Params{_NAME[m]}"] = f"{v[f'params:{m}']:,}".replace(",", "{,}")
    return out


def write_numbers(tex, **inputs) -> str:
    """Every number of the paper's text as a LaTeX macro, from the results ``inputs``, into ``tex``."""
    m = macros(collect(**inputs))
    lines = ["% Generated by `flowmo paper-numbers` from the workflow's results; do not edit."]
    lines += [f"\\newcommand{{\\{k}}}{{{m[k]}}}" for k in sorted(m)]
    text = "\n".join(lines) + "\n"
    atomic_write_text(tex, text)
    return text
