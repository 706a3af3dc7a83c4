"""Every number and every directional word of the paper's text, from this run, as LaTeX macros
(``paper/generated/numbers.tex``).

* ``collect`` reads prediction summary, ablation, probes, planning summary and parameter counts into one flat
  dict of values; ``macros`` formats them as the text prints them.
* ``protocol_macros``: the protocol the run actually used (episodes, transitions, image size, steps, batch,
  learning rate, windows, planner budget, episodes per cell, bar and heatmap cell, the training device), from
  its config, datasets and model files.
* ``prose_macros``: each directional phrase from its claim's verdict in ``results/claims.csv``: the paper's
  own phrase where the claim holds, its negation or a hedged form where it does not.
* ``banner``: at any profile but the paper's, a boxed note for page 1 with the profile's sizes beside the
  paper's and the claims summary lines.
"""

from __future__ import annotations

import json
from pathlib import Path

from flowmo.claims.evidence import data_counts
from flowmo.claims.verdicts import MAGNITUDE_FAR, profile_name, tally
from flowmo.figures.ablation_table import values as ablation_values
from flowmo.figures.common import BOATS, LABELS, FigureError, read_csv
from flowmo.io import atomic_write_text
from flowmo.names import MACROS, PAPER_METHODS, PAPER_MODELS, PAPER_PROBE_TARGETS
from flowmo.paper import values as P


def collect(prediction_summary, ablation, probes, plan_summary, params) -> dict:
    v: dict = {}
    rows = read_csv(prediction_summary, ("model", "pos@20", "pos@60", "heading@60"))
    pred = {r["model"]: r for r in rows}
    missing = [m for m in PAPER_MODELS if m not in pred]
    if missing:
        raise FigureError(f"{prediction_summary}: lacks model(s) {missing}")
    for m in PAPER_MODELS:
        for k in ("pos@20", "pos@60", "heading@60"):
            v[f"{k}:{m}"] = float(pred[m][k])
    for k in ("pos@20", "pos@60", "heading@60"):
        others = {m: v[f"{k}:{m}"] for m in PAPER_MODELS if m != "flowmo"}
        closest = min(others, key=others.get)
        v[f"{k}:closest"] = closest
        v[f"{k}:closest_value"] = others[closest]
        v[f"{k}:gain_pct"] = 100 * (1 - v[f"{k}:flowmo"] / others[closest])
    for (c, h), (mean, _, _) in ablation_values(ablation).items():
        v[f"ablation:{c}:pos@{h}"] = mean
    rows = read_csv(probes, ("model", "features", "target", "r2"))
    for r in rows:
        v[f"probe:{r['model']}:{r['features']}:{r['target']}"] = float(r["r2"])
    for t in PAPER_PROBE_TARGETS:
        if f"probe:flowmo:z+c:{t}" not in v:
            raise FigureError(f"{probes}: lacks FlowMo-WM's [z, c] probe of {t}")
    rows = read_csv(plan_summary, ("method", "boat", "task", "flow", "episodes", "successes", "failure_pct"))
    agg = {(r["method"], r["boat"]): r for r in rows if r["task"] == "all" and r["flow"] == "all"}
    for m in PAPER_METHODS:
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
            if r["boat"] == b and r["task"] == "all" and r["flow"] != "all" and r["method"] in PAPER_METHODS:
                fails.setdefault(r["method"], []).append(float(r["failure_pct"]))
        spreads = [max(f) - min(f) for f in fails.values() if f]
        means = [sum(f) / len(f) for f in fails.values() if f]
        v[f"plan:{b}:flow_spread"] = sum(spreads) / len(spreads) if spreads else float("nan")
        v[f"plan:{b}:mean_failure"] = sum(means) / len(means) if means else float("nan")
    rows = read_csv(params, ("model", "params", "paper_params"))
    for r in rows:
        if r["model"] in PAPER_MODELS:
            v[f"params:{r['model']}"] = int(r["params"])
            v[f"paper_params:{r['model']}"] = int(r["paper_params"])
    counts = [v[f"params:{m}"] for m in PAPER_MODELS if f"params:{m}" in v]
    v["params:spread_pct"] = 100 * (max(counts) - min(counts)) / min(counts)
    return v


_METRIC = {"pos@20": "PosTwenty", "pos@60": "PosSixty", "heading@60": "HeadingSixty"}


def macros(v: dict) -> dict:
    """{macro name: text} for numbers.tex (names are letters only, as LaTeX needs)."""
    out = {}
    for k, name in _METRIC.items():
        for m in PAPER_MODELS:
            out[f"{name}{MACROS[m]}"] = f"{v[f'{k}:{m}']:.3f}"
        out[f"{name}Closest"] = f"{v[f'{k}:closest_value']:.3f}"
        out[f"{name}ClosestName"] = LABELS[v[f"{k}:closest"]]
        out[f"{name}Gain"] = f"{v[f'{k}:gain_pct']:.0f}"
    for c in ("inferred", "zero", "shuffled"):
        for h, name in ((20, "PosTwenty"), (60, "PosSixty")):
            out[f"Ablation{c.capitalize()}{name}"] = f"{v[f'ablation:{c}:pos@{h}']:.3f}"
    for t, name in (("momentum", "Momentum"), ("local_flow", "LocalFlow"), ("drift", "Drift")):
        out[f"ProbeZC{name}"] = f"{v[f'probe:flowmo:z+c:{t}']:.3f}"
    for m in PAPER_METHODS:
        if f"plan:{m}:episodes" not in v:
            continue
        out[f"Plan{MACROS[m]}Successes"] = f"{v[f'plan:{m}:successes']:,}"
        out[f"Plan{MACROS[m]}Episodes"] = f"{v[f'plan:{m}:episodes']:,}"
        out[f"Plan{MACROS[m]}SuccessPct"] = f"{v[f'plan:{m}:success_pct']:.1f}"
        for b in BOATS:
            if f"plan:{m}:{b}:episodes" in v:
                out[f"Plan{MACROS[m]}{b.capitalize()}Successes"] = f"{v[f'plan:{m}:{b}:successes']:,}"
                out[f"Plan{MACROS[m]}{b.capitalize()}Episodes"] = f"{v[f'plan:{m}:{b}:episodes']:,}"
    others = sorted((v[f"plan:{m}:success_pct"] for m in PAPER_MODELS[1:] if f"plan:{m}:success_pct" in v),
                    reverse=True)
    out["PlanOthersSuccessPct"] = ", ".join(f"{x:.1f}\\%" for x in others)
    for m in PAPER_MODELS:
        if f"params:{m}" in v:
            out[f"Params{MACROS[m]}"] = f"{v[f'params:{m}']:,}".replace(",", "{,}")
    return out


_WORDS = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight", 9: "nine",
          10: "ten"}


def _int(n: int) -> str:
    """An integer as the text prints it in math mode: 2{,}400."""
    return f"{int(n):,}".replace(",", "{,}")


_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\^{}"}


def _tex_escape(text: str) -> str:
    return "".join(_TEX_SPECIAL.get(ch, ch) for ch in text)


def _lr(x: float) -> str:
    mantissa, exponent = f"{x:.0e}".split("e")
    return f"{mantissa}\\times10^{{{int(exponent)}}}"


def trained_on(model_files) -> str:
    """The device the models were trained on, from their files, as the text names it."""
    from flowmo.checkpoints import MODEL_FORMAT, load_checkpoint

    names = sorted({load_checkpoint(f, MODEL_FORMAT).get("trained_on", "an unrecorded device") for f in model_files})
    out = []
    for n in names:
        if "CPU" in n:
            out.append(f"a CPU ({n.replace(' CPU,', ',')})")
        else:
            out.append(f"{'an' if n[:1].upper() in 'AEIOUN' else 'a'} {n} GPU")
    return _tex_escape(" and ".join(out))


def protocol_values(cfg: dict, train_data, test_data, plan_summary) -> dict:
    """The protocol this run used, in the paper's terms (``flowmo.paper.values.COUNTS`` and ``PROTOCOL``)."""
    from flowmo.windows import HISTORY

    tr, te = (json.loads((Path(d) / "manifest.json").read_text()) for d in (train_data, test_data))
    tasks, flows = len(cfg["plan"]["tasks"]), len(cfg["plan"]["flows"])
    per_cell = int(cfg["plan"]["episodes"])
    rows = read_csv(plan_summary, ("method", "boat", "task", "flow", "episodes"))
    agg = {int(r["episodes"]) for r in rows if r["task"] == "all" and r["flow"] == "all"}
    if agg != {per_cell * tasks * flows}:
        raise FigureError(f"{plan_summary}: episodes per boat and method {sorted(agg)}, but the config's grid has "
                          f"{per_cell * tasks * flows}")
    pl = cfg["plan"]["planner"]
    return {**data_counts(cfg, tr, te), "episode_steps": tr["steps"], "image_size": int(cfg["render"]["size"]),
            "history": HISTORY, "horizon": int(cfg["windows"]["horizon"]),
            "steps": int(cfg["train"]["steps"]), "batch": int(cfg["train"]["batch"]), "lr": float(cfg["train"]["lr"]),
            "candidates": int(pl["candidates"]), "planner_horizon": int(pl["horizon"]),
            "iterations": int(pl["iterations"]), "elites": int(pl["elites"]), "replan_every": int(pl["replan_every"]),
            "tasks": tasks, "flows": flows, "episodes_per_cell": per_cell, "episodes_per_bar": per_cell * flows,
            "episodes_per_heatmap_cell": per_cell * tasks, "episodes_per_boat_and_method": per_cell * tasks * flows}


def protocol_macros(pv: dict, profile: str, device: str) -> dict:
    out = {"TrainEpisodes": _int(pv["train_episodes"]), "EpisodeSteps": _int(pv["episode_steps"]),
           "TrainTransitions": _int(pv["train_transitions"]), "TrainStates": _int(pv["train_states"]),
           "TestEpisodes": _int(pv["test_episodes"]), "TestTransitions": _int(pv["test_transitions"]),
           "ImageSize": _int(pv["image_size"]), "HistoryLength": _int(pv["history"]), "Horizon": _int(pv["horizon"]),
           "ValidWindows": _int(pv["valid_windows"]), "WindowPool": _int(pv["window_pool"]),
           "EvalWindows": _int(pv["eval_windows"]), "TrainSteps": _int(pv["steps"]), "BatchSize": _int(pv["batch"]),
           "LearningRate": _lr(pv["lr"]), "PlanCandidates": _int(pv["candidates"]),
           "PlanHorizon": _int(pv["planner_horizon"]), "PlanElites": _int(pv["elites"]),
           "PlanRounds": _WORDS.get(pv["iterations"], str(pv["iterations"])),
           "PlanTasksWord": _WORDS.get(pv["tasks"], str(pv["tasks"])),
           "PlanFlowsWord": _WORDS.get(pv["flows"], str(pv["flows"])), "PlanTasks": _int(pv["tasks"]),
           "PlanFlows": _int(pv["flows"]), "EpisodesPerCell": _int(pv["episodes_per_cell"]),
           "EpisodesPerBar": _int(pv["episodes_per_bar"]),
           "EpisodesPerHeatmapCell": _int(pv["episodes_per_heatmap_cell"]),
           "EpisodesPerBoatMethod": _int(pv["episodes_per_boat_and_method"]), "TrainDevice": device,
           "ProtocolName": "the paper protocol" if profile == "paper" else f"this run ({profile} profile)"}
    return out


#: The verdicts under which a claim's direction holds (its magnitude need not: the text's numbers are the run's).
HOLDS = ("reproduced", "direction", MAGNITUDE_FAR)


def _holds(verdicts: dict, *ids) -> str:
    """'yes' where every claim's direction holds (``HOLDS``), 'no' where every one is contradicted, else
    'unclear'."""
    got = [verdicts[i] for i in ids]
    if all(v in HOLDS for v in got):
        return "yes"
    if all(v == "contradicted" for v in got):
        return "no"
    return "unclear"


def prose_macros(verdicts: dict, v: dict) -> dict:
    """Each directional phrase of the text from its claims' verdicts (the paper's phrase where they hold)."""
    def pick(state, yes, no, unclear):
        return {"yes": yes, "no": no, "unclear": unclear}[state]

    g20, g60 = v["pos@20:gain_pct"], v["pos@60:gain_pct"]
    words = ["lower" if g > 0 else "higher" for g in (g20, g60)]
    if words[0] == words[1]:
        gains = f"approximately ${abs(g20):.0f}\\%$ and ${abs(g60):.0f}\\%$ {words[0]} position error, respectively"
    else:
        gains = (f"approximately ${abs(g20):.0f}\\%$ {words[0]} and ${abs(g60):.0f}\\%$ {words[1]} position error, "
                 f"respectively")
    unsure = [h for h, i in ((20, "lowest_pos20"), (60, "lowest_pos60")) if verdicts[i] == "inconclusive"]
    if unsure:
        gains += (f" (at horizon {' and '.join(map(str, unsure))} the difference is not significant at 95\\%)")
    ablation_all = _holds(verdicts, "zero_raises_pos20", "zero_raises_pos60", "shuffled_raises_pos20",
                          "shuffled_raises_pos60")
    improves = _holds(verdicts, "lowest_pos60")
    return {
        "GainSentence": f"This corresponds to {gains}.",
        "HeadingTrend": pick(_holds(verdicts, "lowest_heading60"), "follows the same trend",
                             "does not follow the same trend", "does not clearly follow the same trend"),
        "ZeroEffect": pick(_holds(verdicts, "zero_raises_pos20", "zero_raises_pos60"), "increases the errors to",
                           "decreases the errors to", "changes the errors, though not significantly in both, to"),
        "ShuffleEffect": pick(_holds(verdicts, "shuffled_worst_pos20", "shuffled_worst_pos60"),
                              "further increases them to", "raises them less than zeroing does, to",
                              "gives errors not significantly above zeroing's in both, at"),
        "AblationConclusion": pick(ablation_all,
                                   "Thus, removing or mismatching only the context pathway substantially "
                                   "destabilizes rollout.",
                                   "Thus, in this run, removing or mismatching the context pathway does not "
                                   "destabilize rollout.",
                                   "Thus, in this run, removing or mismatching the context pathway does not "
                                   "consistently destabilize rollout."),
        "AblationsShow": pick(ablation_all, "show", "do not show", "do not clearly show"),
        "TogetherSentence": pick(
            ablation_all,
            "Together, the ablations and probes support the intended role of the temporal factorization: the "
            "context branch is not just extra capacity, but a pathway whose contents affect rollout behavior.",
            "Together, the ablations and probes of this run do not support the intended role of the temporal "
            "factorization: removing or mismatching the context does not make rollout worse.",
            "Together, the ablations and probes of this run support the intended role of the temporal "
            "factorization only in part: not every change of the context makes rollout significantly worse."),
        "Improves": pick(improves, "improves", "does not improve", "does not significantly improve"),
        "MomentumSentence": pick(
            _holds(verdicts, "momentum_decodable"),
            "Momentum is linearly decodable from $[z_t,c_t]$ with $R^2=\\ProbeZCMomentum$, indicating that the "
            "learned representation contains substantial motion-state information even though velocity is never "
            "used as a training target.",
            "Momentum is not linearly decodable from $[z_t,c_t]$ in this run ($R^2=\\ProbeZCMomentum$), so the "
            "learned representation does not show the substantial motion-state information the paper reports.",
            "Momentum is not clearly linearly decodable from $[z_t,c_t]$ in this run ($R^2=\\ProbeZCMomentum$).")
        ,
        "FlowProbeSentence": pick(
            _holds(verdicts, "local_flow_near_zero", "drift_near_zero"),
            "Local flow and episode-level drift have near-zero linear $R^2$ ($\\ProbeZCLocalFlow$ and "
            "$\\ProbeZCDrift$), which suggests that the context improves prediction through a task-useful latent "
            "code rather than by storing a trivially linear physical current vector.",
            "Local flow and episode-level drift do not have near-zero linear $R^2$ in this run "
            "($\\ProbeZCLocalFlow$ and $\\ProbeZCDrift$).",
            "Local flow and episode-level drift do not both have a significantly near-zero linear $R^2$ in this run "
            "($\\ProbeZCLocalFlow$ and $\\ProbeZCDrift$)."),
        "HighestSuccess": pick(_holds(verdicts, "best_learned_planner_both"), "has the highest success rate",
                               "does not have the highest success rate",
                               "is not significantly ahead of the other planners in success rate"),
        "FlowSensitivity": pick(
            _holds(verdicts, *(f"flow_sensitive_{m}" for m in PAPER_METHODS)),
            "is consistently more sensitive", "is not more sensitive",
            "is on average, though not for every method, more sensitive"
            if sum(verdicts[f"flow_sensitive_{m}"] in HOLDS for m in PAPER_METHODS)
            > sum(verdicts[f"flow_sensitive_{m}"] == "contradicted" for m in PAPER_METHODS)
            else "is not consistently more sensitive"),
    }


def banner(profile: str, pv: dict, lines: list[str]) -> str:
    """Page 1's boxed note where the profile is not the paper's (empty at the paper's)."""
    if profile == "paper":
        return ""
    pp, pc = P.PROTOCOL, P.COUNTS

    def pair(ours, paper):
        return f"{_int(ours)} (paper: {_int(paper)})"

    sizes = [f"{pair(pv['train_episodes'], pc['train_episodes'])} training episodes",
             f"{pv['image_size']} px images (paper: {pp['image_size']})",
             f"{pair(pv['steps'], pp['steps'])} training steps of batch {pair(pv['batch'], pp['batch'])}",
             f"{pair(pv['eval_windows'], pc['eval_windows'])} evaluation windows",
             f"a planner of {pv['candidates']}$\\times${pv['planner_horizon']}$\\times${pv['iterations']} "
             f"replanning every {pv['replan_every']} steps (paper: {pp['candidates']}$\\times$"
             f"{pp['planner_horizon']}$\\times${pp['iterations']}, every step)",
             f"{pair(pv['episodes_per_cell'], pc['episodes_per_cell'])} episodes per planning cell"]
    claims = " ".join(f"{_tex_escape(line)}." for line in lines)
    return ("\\noindent\\fbox{\\parbox{\\dimexpr\\linewidth-2\\fboxsep-2\\fboxrule}{\\small\\textbf{Built from "
            f"the {profile} profile, not the paper's.}} Its numbers come from {', '.join(sizes)}. "
            f"Every number and directional sentence below is this run's. {claims} "
            "Each claim's verdict and interval: \\texttt{results/claims.md}.}}\\par\\medskip")


def write_numbers(tex, cfg, claims, prediction_summary, ablation, probes, plan_summary, params, train_data,
                  test_data, **models) -> str:
    """Every number and directional phrase of the paper's text as a LaTeX macro, from this run's results
    (``claims`` is ``results/claims.csv``; ``models`` the four model files), into ``tex``."""
    v = collect(prediction_summary, ablation, probes, plan_summary, params)
    rows = read_csv(claims, ("id", "group", "verdict", "comparable"))
    verdicts = {r["id"]: r["verdict"] for r in rows}
    profile = profile_name(cfg)
    pv = protocol_values(cfg, train_data, test_data, plan_summary)
    m = {**macros(v), **protocol_macros(pv, profile, trained_on(models.values())), **prose_macros(verdicts, v),
         "ProfileBanner": banner(profile, pv, tally(rows, profile))}
    lines = ["% Generated by `flowmo paper-numbers` from the workflow's results; do not edit."]
    lines += [f"\\newcommand{{\\{k}}}{{{m[k]}}}" for k in sorted(m)]
    text = "\n".join(lines) + "\n"
    atomic_write_text(tex, text)
    return text
