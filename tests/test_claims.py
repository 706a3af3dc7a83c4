"""The claims check and the paper's generated text on planted results where every answer is known.

``planted`` writes a whole results tree (per-window errors, probes, planning episodes, parameter counts, dataset
manifests) whose values are the paper's own, at the paper profile's sizes; every claim is then *reproduced*.
Each test plants one change and asserts the verdict it must give.
"""

import copy
import csv
import json
import re

import numpy as np
import pytest
import torch
from conftest import profile

from flowmo.claims.catalogue import QUANTITIES, claims
from flowmo.claims.report import write_claims
from flowmo.config import REPO_ROOT
from flowmo.figures.common import FigureError
from flowmo.io import write_csv
from flowmo.names import BOATS, LABELS, LOS_METHODS, PAPER_METHODS, PAPER_MODELS
from flowmo.paper import values as P
from flowmo.plan.calibration import fitted_entries

#: The paper and default profiles, with 200 bootstrap resamples and permutations instead of 1,000: the planted
#: effects are far from every threshold, and a p value still resolves to 1 / 201, well below the 2.5 % a verdict
#: needs; the profile is the paper's all the same (the resample count is in no claim's protocol).
PAPER_CFG = profile("paper")
DEFAULT_CFG = profile("default")
for _cfg in (PAPER_CFG, DEFAULT_CFG):
    _cfg["eval"]["bootstrap"] = 200
#: The paper profile with 4 episodes per planning cell instead of 50, for the tests whose planted effects need no
#: more (those of claims other than planning, and Table 1's entries planted far off): every claim's protocol but
#: the counts' is still the paper's (``plan.episodes`` is in no other), and the grid is a twelfth of the size.
SMALL_GRID_CFG = copy.deepcopy(PAPER_CFG)
SMALL_GRID_CFG["plan"]["episodes"] = 4
N_WINDOWS, N_EPISODES, H = 480, 96, 60
#: The paper's prediction numbers, as planted (the comparison models' other values: clearly worse).
PREDICTION = {"flowmo": {"pos@20": 0.151, "pos@60": 0.344, "heading@60": 0.110},
              "lewm": {"pos@20": 0.300, "pos@60": 0.550, "heading@60": 0.200},
              "rssm": {"pos@20": 0.260, "pos@60": 0.426, "heading@60": 0.122},
              "tdmpc2": {"pos@20": 0.223, "pos@60": 0.500, "heading@60": 0.160}}
CONTEXT = {"inferred": (0.151, 0.344), "zero": (0.441, 0.840), "shuffled": (0.563, 1.100)}
PROBES = {"momentum": (0.667, 0.62, 0.71), "local_flow": (0.01, -0.03, 0.05), "drift": (-0.02, -0.06, 0.03)}


def base_plan() -> dict:
    """{(method, boat): [success fraction, distance, energy, steps]}: Table 1."""
    return {k: [v[0] / 100, *v[1:]] for k, v in P.TABLE1.items()}


def _profile(h: int) -> float:
    return h / 20 if h <= 20 else 1 + (h - 20) / 40


def _errors(values: dict, rng) -> dict:
    """(N, H) errors whose means at h = 20 and 60 are the planted ones (noise 5 % per window)."""
    out = {}
    for metric, (v20, v60) in values.items():
        cols = np.array([v20 * _profile(h) if h <= 20 else v20 + (v60 - v20) * (h - 20) / 40 for h in range(1, H + 1)])
        noise = 1 + 0.05 * rng.standard_normal((N_WINDOWS, 1))
        out[metric] = cols * noise / noise.mean()
    return out


def rising(boat, task, flow, i, n) -> float:
    """Planted flow strength: rising with the episode's index in its cell, so the first ones, which succeed,
    meet the weakest flows (failure rises with strength under every method that fails at all)."""
    return 0.05 + 0.6 * (i + 0.5) / n


def ceiling_fails_strongest(boat, task, flow, i, n) -> bool:
    """Planted planner's ceiling: the twin fails the last tenth of each cell (its strongest flows, as ``rising``
    plants them), the triangle never."""
    return not (boat == "twin" and i >= 0.9 * n)


def planted(root, cfg=PAPER_CFG, prediction=None, context=None, probes=None, plan=None, twin_spread=0.1,
            flip_episodes=None, strength=rising, ceiling=ceiling_fails_strongest):
    """A results tree with the planted values; returns the inputs of ``write_claims`` (and the files the
    paper's numbers read)."""
    from flowmo.evaluate import write_errors
    from flowmo.plan.cell import CSV_COLUMNS, summarize

    prediction = copy.deepcopy(prediction or PREDICTION)
    context, probes, plan = context or CONTEXT, probes or PROBES, plan or base_plan()
    rng = np.random.default_rng(0)
    ev = root / "eval"
    (ev / "errors").mkdir(parents=True, exist_ok=True)
    episode = np.repeat(np.arange(N_EPISODES), N_WINDOWS // N_EPISODES)
    files = {}
    for m in PAPER_MODELS:
        p = prediction[m]
        e = _errors({"position": (p["pos@20"], p["pos@60"]), "heading": (p["heading@60"], p["heading@60"])}, rng)
        write_errors(ev / "errors" / f"{m}.npz", {f"{m}/{k}": v for k, v in e.items()}, episode)
        files[f"prediction_{m}"] = ev / "errors" / f"{m}.npz"
    ctx = {}
    for c, (v20, v60) in context.items():
        e = _errors({"position": (v20, v60), "heading": (0.1, 0.1)}, rng)
        ctx.update({f"{c}/{k}": v for k, v in e.items()})
    write_errors(ev / "errors" / "ablation.npz", ctx, episode)
    write_csv(ev / "ablation.csv", ["context", "h", "metric", "mean", "lo", "hi"],
         [[c, h, "position", f"{ctx[f'{c}/position'][:, h - 1].mean():.6f}", 0, 9] for c in context for h in (20, 60)])
    write_csv(ev / "prediction_summary.csv", ["model", "pos@20", "pos@60", "heading@60"],
         [[m, *(prediction[m][k] for k in ("pos@20", "pos@60", "heading@60"))] for m in PAPER_MODELS])
    rows = [["flowmo", f, t, *v, 240, 240] for f in ("z", "c", "z+c") for t, v in probes.items()]
    write_csv(ev / "probes.csv", ["model", "features", "target", "r2", "lo", "hi", "n_fit", "n_score"], rows)
    write_csv(root / "tables/params.csv", ["model", "label", "params", "paper_params", "rel_diff_pct"],
         [["flowmo", "FlowMo-WM", 664220, 663964, 0.039], ["lewm", "LeWorldModel", 665040, 664612, 0.064],
          ["rssm", "PlaNet/RSSM", 664728, 664644, 0.013], ["tdmpc2", "TD-MPC2", 667796, 667780, 0.002]])
    for split, n in (("train", cfg["data"]["train_episodes"]), ("test", cfg["data"]["test_episodes"])):
        (root / "data" / split).mkdir(parents=True, exist_ok=True)
        manifest = {"n_episodes": n, "steps": cfg["data"]["steps"]}
        (root / "data" / split / "manifest.json").write_text(json.dumps(manifest))
    # planning: per cell, round(p n) successes (the first ones), the twin's success moved up in every other flow
    # family and down in the rest by ``twin_spread`` (its flow sensitivity; the mean stays Table 1's), constant
    # distance, energy and steps
    n = int(cfg["plan"]["episodes"])
    lines = []
    for (m, b), (p, dist, energy, steps) in plan.items():
        for t in cfg["plan"]["tasks"]:
            for f in cfg["plan"]["flows"]:
                d = min(twin_spread, p, 1 - p) if b == "twin" else 0.0
                q = p + d if cfg["plan"]["flows"].index(f) % 2 == 0 else p - d
                k = int(round(q * n))
                for i in range(n):
                    ok = i < k
                    if flip_episodes and (m, b) in flip_episodes:
                        ok = flip_episodes[(m, b)](t, f, i, ok)
                    lines.append([m, b, t, f, i, int(ok), dist, energy, int(round(steps))])
    cells = root / "plan/all_cells.csv"
    write_csv(cells, CSV_COLUMNS, lines)
    write_csv(root / "plan/flow_strength.csv", ["boat", "task", "flow", "episode", "strength"],
              [[b, t, f, i, f"{strength(b, t, f, i, n):.6f}"] for b in ("twin", "triangle")
               for t in cfg["plan"]["tasks"] for f in cfg["plan"]["flows"] for i in range(n)])
    summarize(cells, summary=root / "plan/summary.csv", episodes=root / "plan/episodes.csv")
    write_csv(root / "plan/ceiling_episodes.csv", CSV_COLUMNS,
              [["ceiling", b, t, f, i, int(ceiling(b, t, f, i, n)), 0.5, 200.0, 250] for b in ("twin", "triangle")
               for t in cfg["plan"]["tasks"] for f in cfg["plan"]["flows"] for i in range(n)])
    return {**files, "ablation_errors": ev / "errors" / "ablation.npz", "probes": ev / "probes.csv",
            "plan_episodes": root / "plan/episodes.csv", "flow_strength": root / "plan/flow_strength.csv",
            "ceiling_episodes": root / "plan/ceiling_episodes.csv",
            "params": root / "tables/params.csv",
            "train_data": root / "data/train", "test_data": root / "data/test"}


def judge(root, cfg=PAPER_CFG, **plant):
    inputs = planted(root, cfg, **plant)
    lines = write_claims(root / "claims.csv", root / "claims.md", cfg, **inputs)
    return {r["id"]: r for r in csv.DictReader(open(root / "claims.csv"))}, lines


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    return judge(tmp_path_factory.mktemp("paper"))


def test_the_papers_own_numbers_reproduce_every_claim(paper_run):
    got, lines = paper_run
    assert set(got) == {c.id for c in claims()}, "one row per claim"
    assert len([c for c in got if c.startswith("table1_")]) == len(P.TABLE1) * len(QUANTITIES), "entry by entry"
    bold = sum(len([m for m in block if P.TABLE1[(m, b)][i] == pick(P.TABLE1[(x, b)][i] for x in block)]) == 1
               for block in (PAPER_MODELS, LOS_METHODS) for b in BOATS
               for i, (_, better) in enumerate(P.TABLE1_QUANTITIES) for pick in [max if better == "higher" else min])
    assert len([c for c in got if c.startswith("bold_")]) == bold, "every bold mark with a single best entry"
    assert len([c for c in got if c.startswith("flow_sensitive_")]) == len(PAPER_METHODS), "'consistently': per method"
    # every entry the LOS search fitted to the paper's reads "fitted", never "reproduced"; every other claim reproduces
    fitted = {f"table1_{m}_{b}_{q}" for m, b, q in fitted_entries()}
    assert len(fitted) == 3 * 2 * 4 and fitted <= set(got)
    bad = {k: (r["verdict"], r["values"]) for k, r in got.items() if r["verdict"] != ("fitted" if k in fitted
                                                                                       else "reproduced")}
    assert not bad, bad
    assert all("fitted: the LOS search of PROTOCOL 15" in got[k]["note"] for k in fitted)
    assert all(" from it (tolerance " in got[k]["values"] for k in fitted)
    assert lines.splitlines()[0].startswith("Claims (profile: paper; 1 training seed): ") and "reproduced, of" in lines
    assert f"{len(fitted)} fitted" in lines.splitlines()[1]
    assert "not comparable" not in lines


def test_no_claim_is_checked_twice():
    rows = claims()
    assert len({c.id for c in rows}) == len(rows)
    texts = [c.text for c in rows]
    assert len(set(texts)) == len(texts)


#: One representative claim in each of the five verdicts of a directional claim (planted: within tolerance;
#: significant with the gain outside its tolerance; a magnitude far off, the pos@60 gain of 19 % measured as
#: 3 %; an interval spanning zero; a reversal).
FIVE_WAYS = {
    "reproduced": ("lowest_pos20", {}),
    # 0.125 m: within tolerance of 0.151, but 44 % below TD-MPC2's 0.223 against the paper's 32 % (band 24-40 %,
    # far band 16-48 %)
    "direction": ("lowest_pos20", {"prediction": {**PREDICTION, "flowmo": {**PREDICTION["flowmo"], "pos@20": 0.125}}}),
    # 0.413 m against PlaNet/RSSM's 0.426: significantly lower, by 3 % where the paper has 19 %
    "direction, magnitude not reproduced": (
        "lowest_pos60", {"prediction": {**PREDICTION, "flowmo": {**PREDICTION["flowmo"], "pos@60": 0.413}}}),
    # FlowMo-WM 0.0005 m ahead of TD-MPC2, well inside the noise: a point above zero, an interval across it
    "inconclusive": ("lowest_pos20",
                     {"prediction": {**PREDICTION, "flowmo": {**PREDICTION["flowmo"], "pos@20": 0.2225}}}),
    "contradicted": ("lowest_pos20",
                     {"prediction": {**PREDICTION, "flowmo": {**PREDICTION["flowmo"], "pos@20": 0.40}}}),
}


@pytest.mark.parametrize("expect", FIVE_WAYS)
def test_each_verdict_on_planted_prediction_errors(expect, tmp_path):
    claim, plant = FIVE_WAYS[expect]
    got, lines = judge(tmp_path, SMALL_GRID_CFG, **plant)
    assert got[claim]["verdict"] == expect, got[claim]
    magnitude = {"reproduced": "within", "direction": "outside", "direction, magnitude not reproduced": "far outside"}
    if expect in magnitude:
        assert got[claim]["magnitude"] == magnitude[expect], got[claim]
    if expect == "direction, magnitude not reproduced":
        assert "1 direction, magnitude not reproduced" in lines.splitlines()[0], "counted apart in the summary"


def test_magnitudes_are_not_judged_at_a_profile_that_is_not_the_papers(tmp_path):
    """The default profile's learned values are not comparable: a 3 % gain stays "direction" there."""
    cfg = copy.deepcopy(DEFAULT_CFG)
    cfg["plan"]["episodes"] = 50
    got, _ = judge(tmp_path, cfg=cfg, **FIVE_WAYS["direction, magnitude not reproduced"][1])
    assert got["lowest_pos60"]["verdict"] == "direction" and got["lowest_pos60"]["magnitude"] == "not comparable"


def _plan_with(key, **change):
    plan = base_plan()
    for i, q in enumerate(("p", "dist", "energy", "steps")):
        if q in change:
            plan[key][i] = change[q]
    return plan


def _pred_with(model, **values):
    return {**PREDICTION, model: {**PREDICTION[model], **values}}


#: Planted reversals, one per directional claim; they touch different claims, so one run plants them all.
REVERSED = {
    # FlowMo-WM worst at every horizon; TD-MPC2 not the closest at h = 20, PlaNet/RSSM not at h = 60
    "prediction": {"flowmo": {"pos@20": 0.40, "pos@60": 0.90, "heading@60": 0.30},
                   "lewm": PREDICTION["lewm"], "rssm": {**PREDICTION["rssm"], "pos@60": 0.80},
                   "tdmpc2": {**PREDICTION["tdmpc2"], "pos@20": 0.50}},
    # zero and shuffled context below the inferred one, shuffled below zero
    "context": {"inferred": (0.151, 0.344), "zero": (0.10, 0.20), "shuffled": (0.05, 0.10)},
    "probes": {"momentum": (0.02, -0.01, 0.05), "local_flow": (0.5, 0.4, 0.6), "drift": (0.5, 0.4, 0.6)},
    # FlowMo-WM at 60 % on both boats; PlaNet/RSSM worse on the triangle than on the twin
    "plan": {**base_plan(), ("flowmo", "twin"): [0.6, 0.608, 232.9, 268.6],
             ("flowmo", "triangle"): [0.6, 0.52, 209.4, 218.1], ("rssm", "triangle"): [0.5, 0.623, 248.2, 223.8]},
    # every method's triangle fails in every shear episode: the triangle the flow-sensitive boat
    "flip_episodes": {(m, "triangle"): (lambda t, f, i, ok: ok and f != "shear") for m in PAPER_METHODS},
    # the twin's failures meet its weakest flows: failure falls with strength, and the twin's falls most
    "strength": lambda b, t, f, i, n: rising(b, t, f, i, n) if b == "triangle" else 0.7 - rising(b, t, f, i, n),
}


def test_every_directional_claim_turns_to_contradicted_on_planted_reversals(tmp_path, paper_run):
    got, _ = judge(tmp_path, **REVERSED)
    directional = [c.id for c in claims() if c.group != "Table 1" and c.effect is not None]
    assert directional, "the catalogue's directional claims"
    assert all(paper_run[0][c]["verdict"] == "reproduced" for c in directional)
    assert {c: got[c]["verdict"] for c in directional} == dict.fromkeys(directional, "contradicted")


def test_the_planner_ceilings_claim_needs_its_failures_to_rise_with_strength_and_reach_the_strongest_bin(
        tmp_path, paper_run):
    claim = "ceiling_strength_raises_failure_twin"
    assert paper_run[0][claim]["verdict"] == "reproduced", paper_run[0][claim]
    note = paper_run[0][claim]["note"]
    assert re.search(r"twin: slope [0-9.]+ .*strongest bin \(0\.5\+\): [0-9.]+ .* % failed \(200 of 520\)", note), note
    # never failing: no slope, nothing in the strongest bin
    got, _ = judge(tmp_path / "never", SMALL_GRID_CFG, ceiling=lambda b, t, f, i, n: True)
    assert got[claim]["verdict"] == "inconclusive", got[claim]
    # failing only in the weakest flows: failure falls with strength
    got, _ = judge(tmp_path / "weakest", SMALL_GRID_CFG, ceiling=lambda b, t, f, i, n: not (b == "twin" and i == 0))
    assert got[claim]["verdict"] == "contradicted", got[claim]
    # rising failure that never reaches the strongest bin's episodes: its control fails
    got, _ = judge(tmp_path / "middle", SMALL_GRID_CFG,
                   ceiling=lambda b, t, f, i, n: not (b == "twin" and i == 2), strength=lambda b, t, f, i, n:
                   (0.05, 0.06, 0.45, 0.55)[i])
    assert got[claim]["verdict"] == "inconclusive", got[claim]
    # without the ceiling's episodes the claim cannot be judged; with episodes that are not the grid's, refused
    inputs = planted(tmp_path / "none", SMALL_GRID_CFG)
    rows = {r["id"]: r for r in _claim_rows(write_claims, tmp_path / "none", SMALL_GRID_CFG,
                                              {**inputs, "ceiling_episodes": None})}
    assert rows[claim]["verdict"] == "inconclusive" and "no episodes" in rows[claim]["note"]
    from flowmo.plan.cell import CSV_COLUMNS

    write_csv(inputs["ceiling_episodes"], CSV_COLUMNS, [["ceiling", "twin", "reach", "none", 99, 1, 0.5, 200, 250]])
    with pytest.raises(FigureError, match="twin episodes of the planner's ceiling that are not the grid's"):
        write_claims(tmp_path / "x.csv", tmp_path / "x.md", SMALL_GRID_CFG, **inputs)


def _claim_rows(fn, root, cfg, inputs):
    fn(root / "claims.csv", root / "claims.md", cfg, **inputs)
    return list(csv.DictReader(open(root / "claims.csv")))


def test_value_claims_reproduced_contradicted_inconclusive_and_not_comparable(tmp_path, paper_run):
    got, _ = judge(tmp_path / "far", plan=_plan_with(("pid_los", "twin"), p=0.6, dist=2.0, energy=400, steps=150))
    for q in ("success_pct", "final_distance", "energy", "steps"):
        assert got[f"table1_pid_los_twin_{q}"]["verdict"] == "contradicted", q
    assert got["table1_estimator_los_twin_success_pct"]["verdict"] == "fitted", "within tolerance, but fitted"
    assert got["table1_oracle_los_twin_success_pct"]["verdict"] == "reproduced", "the search left Oracle-Flow out"
    # just outside the tolerance, with an interval that still reaches it: 80.0 % against a band from 80.4, on
    # 2,000 episodes
    got, _ = judge(tmp_path / "near", plan=_plan_with(("pid_los", "twin"), p=0.795))
    assert got["table1_pid_los_twin_success_pct"]["verdict"] == "inconclusive", got["table1_pid_los_twin_success_pct"]
    # a count of the protocol: exact, or contradicted (a training set one episode short of the config's)
    inputs = planted(tmp_path / "count")
    (inputs["train_data"] / "manifest.json").write_text(json.dumps({"n_episodes": 2399, "steps": 300}))
    write_claims(tmp_path / "count.csv", tmp_path / "count.md", PAPER_CFG, **inputs)
    got = {r["id"]: r for r in csv.DictReader(open(tmp_path / "count.csv"))}
    assert got["protocol_counts"]["verdict"] == "contradicted" and "train episodes: 2,399" in got["protocol_counts"][
        "values"]
    # the default profile: LOS values and parameter counts are comparable, the learned models' are not
    cfg = copy.deepcopy(DEFAULT_CFG)
    cfg["plan"]["episodes"] = 50  # the planted episodes (so a custom profile: the default with 50 per cell)
    got, lines = judge(tmp_path / "default", cfg=cfg)
    assert got["table1_flowmo_twin_success_pct"]["verdict"] == "not comparable"
    assert got["lowest_pos20"]["verdict"] == "direction", "significant, its values not comparable"
    assert "not comparable at this profile" in got["lowest_pos20"]["values"]
    assert got["table1_pid_los_twin_success_pct"]["verdict"] == "fitted", "the LOS world is the paper's, fitted"
    assert got["params_matched"]["verdict"] == "reproduced" and got["protocol_counts"]["verdict"] == "not comparable"
    assert lines.startswith("Claims (profile: custom; 1 training seed): ")
    assert "values not comparable at this profile for" in lines


def test_table1_entries_and_bold_marks_flip(tmp_path):
    """Every Table 1 entry turns to contradicted when its value is planted far off, and each bold mark when the
    paper's best entry of a column is planted worst."""
    cols = ("p", "dist", "energy", "steps")
    far = {"p": lambda v: v - 0.4 if v > 0.5 else v + 0.4, "dist": lambda v: 3 * v, "energy": lambda v: 3 * v,
           "steps": lambda v: 0.4 * v}
    plan = base_plan()
    for key in plan:  # every entry off at once: each entry's verdict reads only its own episodes
        plan[key] = [far[c](v) for c, v in zip(cols, plan[key])]
    got, _ = judge(tmp_path / "far", SMALL_GRID_CFG, plan=plan)
    entries = [c for c in got if c.startswith("table1_")]
    assert all(got[c]["verdict"] == "contradicted" for c in entries), \
        {c: got[c]["verdict"] for c in entries if got[c]["verdict"] != "contradicted"}
    bold = [c for c in claims() if c.id.startswith("bold_")]
    worst = base_plan()
    for c in bold:
        _, block, boat, *q = c.id.split("_")
        q = "_".join(q)
        i = QUANTITIES.index(q)
        methods = PAPER_MODELS if block == "learned" else tuple(m for m in PAPER_METHODS if m not in PAPER_MODELS)
        top = [m for m in methods if c.text.startswith(f"Table 1 bold: {LABELS[m]} ")]
        assert len(top) == 1, c.text
        worst[(top[0], boat)][i] = (0.3 if i == 0 else 10 * worst[(top[0], boat)][i])
    got, _ = judge(tmp_path / "worst", SMALL_GRID_CFG, plan=worst)
    assert all(got[c.id]["verdict"] == "contradicted" for c in bold), \
        {c.id: got[c.id]["verdict"] for c in bold if got[c.id]["verdict"] != "contradicted"}


def test_claims_are_deterministic_and_refuse_mismatched_inputs(tmp_path, paper_run):
    from flowmo.figures.common import FigureError

    inputs = planted(tmp_path / "a", SMALL_GRID_CFG)
    write_claims(tmp_path / "a.csv", tmp_path / "a.md", SMALL_GRID_CFG, **inputs)
    write_claims(tmp_path / "b.csv", tmp_path / "b.md", SMALL_GRID_CFG, **inputs)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert (tmp_path / "a.md").read_bytes() == (tmp_path / "b.md").read_bytes()
    rows = list(csv.reader(open(inputs["plan_episodes"])))
    write_csv(inputs["plan_episodes"], rows[0], [r for r in rows[1:] if not (r[0] == "lewm" and r[4] == "3")])
    with pytest.raises(FigureError, match="did not meet the same twin episodes"):
        write_claims(tmp_path / "c.csv", tmp_path / "c.md", SMALL_GRID_CFG, **inputs)


# ---- the paper's generated text -----------------------------------------------------------------------------

def _model_files(root, device="NVIDIA RTX 5090"):
    from flowmo.checkpoints import MODEL_FORMAT, VERSION

    out = {}
    for m in PAPER_MODELS:
        out[m] = root / f"{m}.pt"
        torch.save({"format": MODEL_FORMAT, "version": VERSION, "trained_on": device}, out[m])
    return out


def numbers(root, cfg=PAPER_CFG, **plant):
    from flowmo.paper.numbers import write_numbers

    inputs = planted(root, cfg, **plant)
    write_claims(root / "claims.csv", root / "claims.md", cfg, **inputs)
    text = write_numbers(root / "numbers.tex", cfg, root / "claims.csv", root / "eval/prediction_summary.csv",
                         root / "eval/ablation.csv", inputs["probes"], root / "plan/summary.csv", inputs["params"],
                         inputs["train_data"], inputs["test_data"], **_model_files(root))
    return dict(re.findall(r"\\newcommand\{\\([A-Za-z]+)\}\{(.*)\}", text))


def test_paper_numbers_and_prose_at_the_paper_profile(tmp_path):
    m = numbers(tmp_path)
    assert m["TrainEpisodes"] == "2{,}400" and m["TrainTransitions"] == "720{,}000" and m["TrainStates"] == "722{,}400"
    assert m["TestTransitions"] == "144{,}000" and m["ImageSize"] == "160" and m["ValidWindows"] == "501{,}600"
    assert m["WindowPool"] == "393{,}216" and m["EvalWindows"] == "16{,}384" and m["TrainSteps"] == "20{,}000"
    assert m["BatchSize"] == "256" and m["LearningRate"] == "3\\times10^{-4}" and m["PlanCandidates"] == "512"
    assert m["PlanRounds"] == "four" and m["EpisodesPerBar"] == "500" and m["EpisodesPerHeatmapCell"] == "200"
    assert m["EpisodesPerBoatMethod"] == "2{,}000" and m["TrainDevice"] == "an NVIDIA RTX 5090 GPU"
    assert m["ProfileBanner"] == "", "no banner at the paper's own profile"
    assert m["GainSentence"] == ("This corresponds to approximately $32\\%$ and $19\\%$ lower position error, "
                                 "respectively.")
    assert m["HeadingTrend"] == "follows the same trend" and m["HighestSuccess"] == "has the highest success rate"
    assert m["FlowSensitivity"] == "is consistently more sensitive" and m["Improves"] == "improves"
    assert m["AblationConclusion"].startswith("Thus, removing or mismatching only the context pathway substantially")
    # every macro the paper source uses is defined
    used = set(re.findall(r"\\([A-Z][A-Za-z]+)", (REPO_ROOT / "paper/flowmo-wm.tex").read_text()))
    assert {u for u in used if u not in ("And", "AND")} <= set(m), used - set(m)


def test_paper_prose_follows_the_verdicts(tmp_path):
    m = numbers(tmp_path / "worse", prediction=_pred_with("flowmo", **{"pos@60": 0.9, "heading@60": 0.3}),
                context={**CONTEXT, "zero": (0.10, 0.2)},
                plan=_plan_with(("flowmo", "twin"), p=0.5),
                flip_episodes={("lewm", "triangle"): lambda t, f, i, ok: ok and f != "shear"})
    assert m["Improves"] == "does not improve" and m["HeadingTrend"] == "does not follow the same trend"
    assert "lower and" in m["GainSentence"] and "higher position error" in m["GainSentence"]
    assert m["ZeroEffect"] == "decreases the errors to" and "does not" in m["AblationConclusion"]
    assert m["HighestSuccess"] != "has the highest success rate"
    assert m["FlowSensitivity"] == "is on average, though not for every method, more sensitive"
    cfg = copy.deepcopy(DEFAULT_CFG)
    cfg["plan"]["episodes"] = 50
    m = numbers(tmp_path / "default", cfg=cfg)
    assert "Built from the custom profile" in m["ProfileBanner"] and "1{,}200 (paper: 2{,}400)" in m["ProfileBanner"]
    assert "Claims (profile: custom)" in m["ProfileBanner"] and m["ProtocolName"] == "this run (custom profile)"


def test_probes_near_zero_need_a_positive_control(tmp_path):
    """A model that decodes nothing (momentum R^2 near zero, as an untrained one gives) must not pass "flow not
    decodable"; the same flow probes pass beside a decodable momentum probe."""
    got, _ = judge(tmp_path / "dead", SMALL_GRID_CFG, probes={**PROBES, "momentum": (0.02, -0.01, 0.05)})
    for claim in ("local_flow_near_zero", "drift_near_zero", "local_flow_near_zero_c", "drift_near_zero_c"):
        assert got[claim]["verdict"] == "inconclusive", got[claim]
        assert "positive control" in got[claim]["note"] and "not above 0.1" in got[claim]["note"]
    assert got["momentum_decodable"]["verdict"] == "contradicted"
    got, _ = judge(tmp_path / "alive", SMALL_GRID_CFG)
    assert got["local_flow_near_zero_c"]["verdict"] == "reproduced" and "above 0.1" in got["local_flow_near_zero_c"][
        "note"]


def _random_outcomes(rate: dict, seed: int):
    """flip_episodes callbacks: each episode of a (method, boat) a success with probability rate[(method, boat)]
    (a function of the flow family), drawn once per (task, family, episode)."""
    rng = np.random.default_rng(seed)
    draws = {}

    def make(key):
        def flip(t, f, i, ok):
            u = draws.setdefault((key, t, f, i), rng.random())
            return bool(u < rate[key](f))
        return flip
    return {key: make(key) for key in rate}


def test_flow_sensitivity_passes_a_real_effect_and_not_binomial_noise_at_the_default_counts(tmp_path):
    """At the default profile's 2 episodes per cell (8 per family): a FlowMo-WM twin at 50 % in every family and a
    triangle at 95 % (the max - min range would call the twin far more flow-sensitive) is not significant; a twin
    failing in every other family is."""
    cfg = copy.deepcopy(DEFAULT_CFG)
    flows = cfg["plan"]["flows"]
    noise = _random_outcomes({("flowmo", "twin"): lambda f: 0.5, ("flowmo", "triangle"): lambda f: 0.95}, 3)
    got, _ = judge(tmp_path / "noise", cfg=cfg, flip_episodes=noise, twin_spread=0.0)
    row = got["flow_sensitive_flowmo"]
    assert row["verdict"] == "inconclusive", row
    ranges = re.search(r"failure range \(max - min\), for reference: twin ([\d.]+).*triangle ([\d.]+)", row["note"])
    assert float(ranges[1]) - float(ranges[2]) >= 25, "the range statistic alone would have called it"
    real = _random_outcomes({("flowmo", "twin"): lambda f: 0.9 if flows.index(f) % 2 else 0.2,
                             ("flowmo", "triangle"): lambda f: 0.95}, 4)
    got, _ = judge(tmp_path / "real", cfg=cfg, flip_episodes=real, twin_spread=0.0)
    assert got["flow_sensitive_flowmo"]["verdict"] == "direction", got["flow_sensitive_flowmo"]
    assert re.search(r"family effect \(families permuted within task\): twin p = 0\.00", got["flow_sensitive_flowmo"][
        "note"])


def test_the_artifacts_own_choices_are_named_where_a_reviewer_reads_the_paper_profile(tmp_path):
    """Each choice every profile makes, with its PROTOCOL section, in config/paper.yaml, the README and the
    claims report, and nobody calls the paper profile the paper's exact protocol."""
    from flowmo.claims.verdicts import ARTIFACT_CHOICES

    yaml_text = (REPO_ROOT / "config/paper.yaml").read_text()
    readme = " ".join((REPO_ROOT / "README.md").read_text().split())
    judge(tmp_path)
    report = (tmp_path / "claims.md").read_text()
    for choice, section in ARTIFACT_CHOICES:
        assert f"{choice} (PROTOCOL {section})" in yaml_text, choice
        assert f"{choice} (PROTOCOL {section})" in readme, choice
        assert f"{choice} (PROTOCOL {section})" in report, choice
    for text in (yaml_text, readme, (REPO_ROOT / "workflow/Snakefile").read_text()):
        assert "paper's exact protocol" not in text.replace("not the paper's exact protocol", "").replace(
            "Not the paper's exact protocol", "")


def test_the_reports_figure_cells_are_the_episodes_own_rates(tmp_path):
    """The claims report's figure cells: each heatmap cell the failure % of that method, boat and family's
    episodes, each per-task cell the success % of that task's, with Wilson intervals and counts."""
    from flowmo.stats import wilson

    flip = {("lewm", "twin"): lambda t, f, i, ok: ok and not (f == "shear" and i < 20)}
    judge(tmp_path, flip_episodes=flip)
    md = (tmp_path / "claims.md").read_text()
    heat = md[md.index("### Failure % per flow family (the heatmap, Figure 5): twin"):]
    header = heat.splitlines()[2].strip("| ").split(" | ")
    row = next(line for line in heat.splitlines() if line.startswith("| LeWorldModel |")).strip("| ").split(" | ")
    episodes = [r for r in csv.DictReader(open(tmp_path / "plan/episodes.csv"))
                if (r["method"], r["boat"], r["flow"]) == ("lewm", "twin", "shear")]
    k = sum(1 - int(r["success"]) for r in episodes)
    lo, hi = wilson(k, len(episodes))
    assert row[header.index("shear")] == f"{100 * k / len(episodes):.1f} [{100 * lo:.1f}, {100 * hi:.1f}] " \
                                         f"(n = {len(episodes)})"
    tasks = md[md.index("### Per-task success % of the learned planners (Figure 4B/C): triangle"):]
    assert tasks.splitlines()[2] == "| method | " + " | ".join(PAPER_CFG["plan"]["tasks"]) + " |"
    assert "| Oracle-Flow LOS |" not in tasks.split("### Failure %")[0], "Figure 4B/C shows the learned planners"


def _two_seeds(root, seed1_prediction):
    """Claims on two planted training seeds: seed 0 the paper's numbers, seed 1 with ``seed1_prediction``."""
    first = planted(root / "seed0")
    second = planted(root / "seed1", prediction=seed1_prediction)
    extra = {f"seed1_{k}": v for k, v in second.items()
             if k.startswith("prediction_") or k in ("ablation_errors", "plan_episodes")}
    lines = write_claims(root / "claims.csv", root / "claims.md", PAPER_CFG, **first, **extra)
    return {r["id"]: r for r in csv.DictReader(open(root / "claims.csv"))}, lines


def test_a_second_seed_that_disagrees_widens_the_intervals_and_unsettles_the_claim(tmp_path, paper_run):
    """Two training seeds: every interval resamples the seeds, then the episodes within a seed. A second seed
    like the first keeps FlowMo-WM's lead reproduced; one whose FlowMo-WM is as far above the closest model as
    the first is below it widens the interval and leaves the lead inconclusive."""
    def width(row):
        return float(row["effect_hi"]) - float(row["effect_lo"])

    agree, lines = _two_seeds(tmp_path / "agree", None)
    assert lines.startswith("Claims (profile: paper; 2 training seeds): ")
    assert "2 training seeds (0, 1)" in (tmp_path / "agree" / "claims.md").read_text()
    worse = copy.deepcopy(PREDICTION)
    worse["flowmo"]["pos@60"] = 2 * PREDICTION["rssm"]["pos@60"] - PREDICTION["flowmo"]["pos@60"]
    disagree, _ = _two_seeds(tmp_path / "disagree", worse)
    one = paper_run[0]
    assert one["lowest_pos60"]["verdict"] == agree["lowest_pos60"]["verdict"] == "reproduced"
    assert width(agree["lowest_pos60"]) < 1.5 * width(one["lowest_pos60"])
    assert width(disagree["lowest_pos60"]) > 5 * width(agree["lowest_pos60"]), "the seeds' spread widens it"
    assert disagree["lowest_pos60"]["verdict"] == "inconclusive"
    assert disagree["lowest_pos20"]["verdict"] == "reproduced", "the seeds agree at h = 20"
    los = [i for i in one if any(i in (f"flow_sensitive_{m}", *(f"table1_{m}_{b}_{q}" for b in BOATS
                                                                   for q in QUANTITIES)) for m in LOS_METHODS)]
    assert len(los) == len(LOS_METHODS) * (1 + len(BOATS) * len(QUANTITIES))
    assert all(agree[i] == one[i] for i in los), "a LOS reference's rows rest on its one run, whatever the seeds"
    inputs = planted(tmp_path / "lacking", SMALL_GRID_CFG)
    with pytest.raises(FigureError, match="training seed 1 has no ablation_errors, plan_episodes"):
        write_claims(tmp_path / "c.csv", tmp_path / "c.md", SMALL_GRID_CFG, **inputs,
                     seed1_prediction_flowmo=inputs["prediction_flowmo"])
    with pytest.raises(FigureError, match="unknown input 'seed1_probes'"):
        write_claims(tmp_path / "c.csv", tmp_path / "c.md", SMALL_GRID_CFG, **inputs, seed1_probes=inputs["probes"])
