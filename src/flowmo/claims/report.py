"""The judged claims as ``results/claims.csv`` and ``results/claims.md`` (``flowmo.claims``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flowmo.claims.catalogue import claims
from flowmo.claims.evidence import Evidence, seed_sources
from flowmo.claims.verdicts import (
    VERDICTS,
    choices_sentence,
    comparable,
    magnitude,
    profile_config,
    profile_name,
    tally,
    value_text,
    verdict,
)
from flowmo.io import atomic_write_text, write_csv
from flowmo.manifest import header_lines
from flowmo.names import BOATS, LABELS, PAPER_METHODS, PAPER_MODELS
from flowmo.ood import read_summary as read_ood_summary
from flowmo.stats import Boot


def judge(ev: Evidence, paper_cfg: dict) -> list[dict]:
    """Every claim with its effect, values and verdict."""
    out = []
    for c in claims():
        eff = c.effect(ev) if c.effect is not None else None
        eff = eff.est() if isinstance(eff, Boot) else eff
        values = c.values(ev)
        ok = comparable(ev.cfg, paper_cfg, c.protocol)
        test = c.test(ev) if c.test is not None else None
        control = c.control(ev) if c.control is not None else (True, "")
        out.append({"claim": c, "effect": eff, "values": values, "comparable": ok, "magnitude": magnitude(values, ok),
                    "verdict": verdict(eff, values, ok, test, control, c.fitted), "note": c.note(ev)})
    return out


def summary_lines(judged: list[dict], profile: str) -> list[str]:
    return tally([{"group": j["claim"].group, "verdict": j["verdict"], "comparable": j["comparable"]}
                  for j in judged], profile)


COLUMNS = ("id", "group", "verdict", "claim", "effect", "effect_lo", "effect_hi", "comparable", "magnitude", "values",
           "note", "statistic", "source")


def seeds_sentence(seeds: list[int]) -> str:
    """What the intervals rest on: one training seed, or several and the two-level bootstrap."""
    if len(seeds) == 1:
        return ("One training seed (train.seeds: [0]): the intervals cover the test and planning episodes, not "
                "training; config/seeds.yaml trains three.")
    return (f"{len(seeds)} training seeds ({', '.join(map(str, seeds))}): every bootstrap interval of a learned "
            "model or planner resamples the seeds, then the episodes within each seed; the learned planners' "
            "success rates in Table 1 take that bootstrap in place of Wilson's, and their permutation and McNemar "
            "tests and figure cells pool the seeds' episodes. The LOS references, which no training touches, rest "
            "on their one run.")


def write_claims(csv, md, cfg, ablation_errors, probes, plan_episodes, params, train_data, test_data,
                 flow_strength, ceiling_episodes=None, ood_summary=None, manifest=None, **runs) -> str:
    """Judge every claim on this run's results; write ``csv`` and ``md`` (grouped by verdict) and return the
    summary lines. ``ceiling_episodes``: the planner's ceiling's episodes (its claim is inconclusive without
    them). ``ood_summary``: the evaluation outside the training distribution (``flowmo.ood``), reported in its
    own section, not judged. ``manifest``: the run's manifest (``flowmo.manifest``), whose commit, profile and
    machine the page opens with. ``runs``: the per-window error files of every model and training seed, and every
    other seed's ablation errors and planning episodes (``seed_sources``)."""
    errors, replicates = seed_sources(runs)
    ev = Evidence(cfg, errors, ablation_errors, probes, plan_episodes, params, train_data, test_data, flow_strength,
                  replicates, ceiling_episodes)
    judged = judge(ev, profile_config("paper"))
    n = len(ev.seeds)
    profile = f"{profile_name(cfg)}; {n} training seed{'s' if n > 1 else ''}"
    rows = []
    for j in judged:
        c, e = j["claim"], j["effect"]
        rows.append([c.id, c.group, j["verdict"], c.text, *(("", "", "") if e is None else
                                                           (f"{e.value:.6g}", f"{e.lo:.6g}", f"{e.hi:.6g}")),
                     "yes" if j["comparable"] else "no", j["magnitude"],
                     "; ".join(value_text(v, j["comparable"]) for v in j["values"]), j["note"], c.statistic, c.source])
    write_csv(csv, COLUMNS, rows)
    lines = summary_lines(judged, profile)
    # the summary first, in two lines (`head -2 results/claims.md`): the title, then Table 1's line
    out = [f"# {lines[0]}", f"**{lines[1]}**", ""]
    if manifest is not None:
        out += ["This run:", "", *header_lines(json.loads(Path(manifest).read_text())), ""]
    out += [
           "Verdicts (`flowmo.claims`, paper/PROTOCOL.md): *reproduced*: the claim's direction is "
           "significant at 95 % and its values are within tolerance of the paper's; *fitted*: a Table 1 entry that "
           "a calibration fitted to the paper's value (PROTOCOL 15), within tolerance, never counted as reproduced; "
           "*direction*: significant, "
           "values outside tolerance or not comparable at this profile; *direction, magnitude not reproduced*: "
           "significant at a comparable profile, a value far outside its tolerance (its whole interval beyond "
           "the tolerance table's `far` band); *inconclusive*: the interval spans no effect, or a positive "
           "control failed; *contradicted*: significant the other way; *not comparable*: a value whose protocol "
           "is not the paper's at this profile. Effect: positive where the paper's direction holds, with its "
           "95 % interval. Magnitude: the values against the paper's (within, outside, far outside, not "
           "comparable).", "", choices_sentence(), "", seeds_sentence(ev.seeds), ""]
    for section, keep in (("Claims", lambda j: j["claim"].group != "Table 1"),
                          ("Table 1, entry by entry, and its bold marks", lambda j: j["claim"].group == "Table 1")):
        out += [f"## {section}", ""]
        for v in VERDICTS:
            group = [j for j in judged if keep(j) and j["verdict"] == v]
            if not group:
                continue
            out += [f"### {v} ({len(group)})", "",
                    "| claim | effect [95 % CI] | magnitude | values | statistic | source |",
                    "|---|---|---|---|---|---|"]
            for j in group:
                c = j["claim"]
                eff = "" if j["effect"] is None else j["effect"].text("{:.3g}")
                vals = "<br>".join(value_text(x, j["comparable"]) for x in j["values"])
                if j["note"]:
                    vals = f"{vals}<br>{j['note']}" if vals else j["note"]
                out.append(f"| {c.text} | {eff} | {j['magnitude']} | {vals} | {c.statistic} | `{c.source}` |")
            out.append("")
    out += figure_cells(ev)
    if ood_summary is not None:
        out += ood_rows(read_ood_summary(ood_summary))
    atomic_write_text(md, "\n".join(out))
    return "\n".join(lines)


def figure_cells(ev: Evidence) -> list[str]:
    """The figures' cells with their 95 % Wilson intervals, as the claims report's last section: per-task
    success of the learned planners (Figure 4B/C) and failure per (method, boat, flow family) (the heatmap).
    The paper prints neither as numbers, so they are reported, not judged."""
    out = ["## The figures' cells (reported, not judged: the paper prints no numbers for them)", ""]
    if len(ev.seeds) > 1:
        out += [f"A learned planner's episodes pooled over the {len(ev.seeds)} training seeds (n counts them all); a "
                "LOS reference's once, as no training touches it.", ""]

    def cell(ok) -> str:
        k, n = int(ok.sum()), len(ok)
        return ev.wilson(k, n).text("{:.1f}") + f" (n = {n})"

    for title, methods, by, rate in (
            ("Per-task success % of the learned planners (Figure 4B/C)", PAPER_MODELS, 0, lambda s: s),
            ("Failure % per flow family (the heatmap, Figure 5)", PAPER_METHODS, 1, lambda s: 1 - s)):
        for b in BOATS:
            levels = list(dict.fromkeys(k[by] for k in ev.grid[("learned", b)]))
            out += [f"### {title}: {b}", "", "| method | " + " | ".join(levels) + " |",
                    "|---|" + "---|" * len(levels)]
            for m in methods:
                group = np.array([k[by] for k in ev.grid[(ev.kind(m), b)]])
                s = rate(ev.plan[(m, b)]["success"])
                out.append(f"| {LABELS[m]} | " + " | ".join(cell(s[group == v]) for v in levels) + " |")
            out.append("")
    return out


def ood_rows(rows: list[dict]) -> list[str]:
    """The evaluation outside the training distribution (``flowmo.ood.summarize_ood``) as the claims report's
    last section, reported, not judged: the Discussion hedges ("the inferred context may extrapolate
    poorly"), so no verdict is given. Per split: FlowMo-WM's pos@60, its margin over the closest comparison
    model and the context's benefit (zero minus inferred context), beside the test split's windows of the same
    families; then every model's pos@1, pos@20 and pos@60."""
    def val(split, lab, stat):
        got = [r for r in rows if r["split"] == split and r["label"] == lab and r["statistic"] == stat]
        return (f"{float(got[0]['mean']):.3f} [{float(got[0]['lo']):.3f}, {float(got[0]['hi']):.3f}]"
                if got else "")

    splits = [s for s in dict.fromkeys(r["split"] for r in rows) if s != "test" and not s.startswith("test:")]
    out = ["## Flows outside the training distribution (reported, not judged: the Discussion says \"may\")", "",
           "Each split of `ood.splits` is generated like the test split and evaluated, never trained on "
           "(`results/eval/ood_summary.csv`, `figures/ood_strength.png`, paper/PROTOCOL.md section 23). "
           "Position error [m] with 95 % bootstrap intervals over each split's episodes, paired across models; "
           "*in distribution*: the test split's windows of the same flow families (the whole test split for a "
           "family held out of training). Margin: the closest "
           "comparison model's pos@60 minus FlowMo-WM's; context benefit: pos@60 with zero context minus with "
           "the inferred one (both positive where FlowMo-WM leads).", "",
           "| split | windows' flow speed, gradient (in -> out) | FlowMo-WM pos@60 (in -> out) | margin over the "
           "closest (in -> out) | context benefit (in -> out) |", "|---|---|---|---|---|"]
    present = {r["split"] for r in rows}
    for s in splits:  # a split of families training lacks has no such windows: the whole test split instead
        ref = f"test:{s}" if f"test:{s}" in present else "test"
        flow = (f"{val(ref, 'windows', 'flow_speed')} m/s, {val(ref, 'windows', 'flow_gradient')} 1/s -> "
                f"{val(s, 'windows', 'flow_speed')} m/s, {val(s, 'windows', 'flow_gradient')} 1/s")
        out.append(f"| {s} (in: {ref}) | {flow} | " + " | ".join(f"{val(ref, lab, 'pos@60')} -> {val(s, lab, 'pos@60')}"
                                                    for lab in ("flowmo", "margin", "context_benefit")) + " |")
    out += ["", "| split | model | pos@1 | pos@20 | pos@60 |", "|---|---|---|---|---|"]
    for split in ["test", *(x for s in splits for x in (f"test:{s}", s) if x in present)]:
        for m in PAPER_MODELS:
            if any(r["split"] == split and r["label"] == m for r in rows):
                out.append(f"| {split} | {LABELS[m]} | " + " | ".join(val(split, m, f"pos@{h}") for h in (1, 20, 60))
                           + " |")
    return [*out, ""]
