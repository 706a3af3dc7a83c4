"""The data's candidates for the twin's routes, by PROTOCOL 25's rule (by hand).

A data candidate is a profile merged over the default (``candidates/<name>.yaml``) that changes how the
training episodes are drawn, for every model alike; its four models are retrained on it with the default's
recipe. The reference's own four models (``reference/default/models``) are the baseline it is paired with.
Four steps, each writing under ``--work/<candidate>`` (``--work/reference`` for the baseline) or reading what
the others wrote there:

- ``data --candidate C``: the candidate's training split, ``data/train``.
- ``response --candidate C --method M``: model M's differential response (``flowmo.plan.ladder
  .replay_response``) on the grid's own states: the learned cells' trajectories under ``--cells`` (a default
  run's ``results/plan``, whose cells the reference's models planned), the same states for the baseline and
  every candidate, both boats: ``response-M.csv``.
- ``keep-baseline --candidate reference --base-plans P``: the baseline's held-out errors and responses (made
  as a candidate's, with ``--candidate reference``, its models linked as ``<model>-b32-s4000.pt`` under
  ``$W/reference/models``) and its validation planning (``P/plan-base-M.csv``) copied into ``--baseline``
  (default ``studies/twin_routes/baseline``, where they are kept with the study).
- ``report --candidate C``: the rule's two conditions against the baseline and the response (with the paired
  change of the explained share over the same decisions), printed and written to ``report-C.md``. It reads
  the held-out errors (``studies/recipe/select_recipe.py predict``, its ``predict.csv`` and per-window
  ``pos20-*.npz`` under ``<candidate>/select``) and the validation planning (``studies/twin_routes/
  plan_candidates.py plan --candidate base``, ``plan-base-M.csv`` under ``--work/C``), and the baseline's
  from ``--baseline``.

    W=/tmp/cand; C=mode_shares; D=studies/twin_routes/data_candidates.py
    .venv/bin/python $D --work $W data --candidate $C
    for m in rssm flowmo tdmpc2 lewm; do .venv/bin/python studies/recipe/train_recipes.py --model $m \\
        --profile studies/twin_routes/candidates/$C.yaml --batch 32 --steps 4000 --every 4000 --threads 1 \\
        --data $W/$C/data --out $W/$C/models; done       # two at a time on 2 cores
    for m in flowmo lewm rssm tdmpc2; do ln -sf $m-b32-s4000.pt $W/$C/models/$m.pt; done
    .venv/bin/python studies/twin_routes/plan_candidates.py --work $W/$C --models $W/$C/models plan \\
        --candidate base --method flowmo                  # and the other three
    .venv/bin/python studies/recipe/select_recipe.py --work $W/$C/select predict $W/$C/models/*-b32-s4000.pt
    .venv/bin/python $D --work $W --cells results/plan response --candidate $C --method flowmo   # and the others
    .venv/bin/python $D --work $W report --candidate $C

``--cells`` needs the grid's learned cells planned by the reference's models, made with the workflow's own
responses of them (which equal the baseline's row for row) by ``.venv/bin/snakemake
results/plan/ladder/response/{model}/twin.response.csv results/plan/ladder/response/{model}/triangle.response.csv
--cores 2 --configfile config/config.yaml config/from-reference.yaml`` with the four models' targets in one
command (45 jobs). The kept baseline records
its models' sha256 (``models.json``); ``report`` refuses it once the reference's models are others.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from flowmo.names import BOATS, MODELS

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, profile_option, read_rows
from studies.twin_routes.plan_candidates import ROUTES, rate_text, read, successes

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
BASELINE = "reference"  # the reference's own models, trained on the default's data
STORED = HERE / "baseline"  # the baseline's measurements as the report reads them (``keep-baseline``)
PREDICT_COLUMNS = ("model", "pos1", "pos20", "pos20_lo", "pos20_hi", "pos60", "heading1")


def candidate_profile(candidate: str) -> Path:
    path = HERE / "candidates" / f"{candidate}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in (HERE / "candidates").glob("*.yaml"))
        raise SystemExit(f"unknown data candidate {candidate!r}: no {path} (known: {', '.join(known)})")
    return path


def snapshot(cfg: dict, method: str) -> str:
    """The name ``train_recipes.py`` gives a model trained at the profile's recipe, without its suffix."""
    return f"{method}-b{cfg['train']['batch']}-s{cfg['train']['steps']}"


def model_file(cfg: dict, work: Path, candidate: str, method: str) -> Path:
    if candidate == BASELINE:
        return ROOT / "reference" / "default" / "models" / f"{method}.pt"
    return work / candidate / "models" / f"{snapshot(cfg, method)}.pt"


def data(profiles, work: Path, candidate: str) -> None:
    from flowmo.data import generate_dataset

    cfg = load_profiles([*profiles, candidate_profile(candidate)])
    generate_dataset(cfg, "train", work / candidate / "data" / "train")


def response(cfg: dict, work: Path, candidate: str, method: str, cells: Path) -> None:
    """Model ``method`` of ``candidate`` replayed over the grid's own learned cells of that method (the states
    its reference planned), both boats, into ``response-<method>.csv``."""
    import tempfile

    from flowmo.io import write_csv
    from flowmo.plan.ladder import RESPONSE_COLUMNS, replay_response

    rows = []
    with tempfile.TemporaryDirectory(prefix="data_candidates-") as tmp:
        for boat in BOATS:
            out = Path(tmp) / f"{boat}.csv"
            replay_response(cfg, method, boat, model_file(cfg, work, candidate, method), cells / method / boat,
                            out)
            rows += [[r[c] for c in RESPONSE_COLUMNS] for r in read_rows(out, RESPONSE_COLUMNS)]
    (work / candidate).mkdir(parents=True, exist_ok=True)
    write_csv(work / candidate / f"response-{method}.csv", RESPONSE_COLUMNS, rows)


def _plans(folder: Path, method: str) -> list[dict]:
    rows = read(folder, "base", method)
    if rows is None:
        raise SystemExit(f"{folder}: no plan-base-{method}.csv (plan_candidates.py plan --candidate base --method "
                         f"{method})")
    return sorted(rows, key=lambda r: (r["boat"], r["task"], r["flow"], int(r["episode"])))


def baseline_files(cfg: dict) -> list[str]:
    """What ``report`` reads of the baseline, relative to its folder: its held-out errors (``select/``), its
    responses and its validation planning."""
    return ["select/predict.csv", *(f"select/pos20-{snapshot(cfg, m)}.npz" for m in MODELS),
            *(f"response-{m}.csv" for m in MODELS), *(f"plan-base-{m}.csv" for m in MODELS)]


def keep_baseline(cfg: dict, work: Path, base_plans: Path, baseline: Path) -> None:
    """The baseline's held-out errors and responses (``--work/reference``) and its validation planning
    (``--base-plans``) copied into ``baseline``, the folder ``report`` reads, so that a later candidate needs
    only its own four trainings and measurements."""
    from flowmo.io import atomic_write_bytes, atomic_write_text

    names = baseline_files(cfg)
    sources = [(base_plans if f.startswith("plan-") else work / BASELINE) / f for f in names]
    missing = [str(s) for s in sources if not s.is_file()]
    if missing:
        raise SystemExit("keep-baseline: missing " + ", ".join(missing))
    for name, source in zip(names, sources):
        (baseline / name).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(baseline / name, source.read_bytes())
    atomic_write_text(baseline / "models.json", json.dumps(_model_hashes(cfg, work), indent=1) + "\n")


def _model_hashes(cfg: dict, work: Path) -> dict:
    """The sha256 of each of the baseline's model files: what its kept measurements were made from."""
    from flowmo.manifest import sha256_file

    return {m: sha256_file(model_file(cfg, work, BASELINE, m)) for m in MODELS}


def check_baseline(cfg: dict, work: Path, baseline: Path) -> None:
    """Refuse a kept baseline whose models are no longer the reference's (a rebuilt reference)."""
    path = baseline / "models.json"
    if not path.is_file():
        raise SystemExit(f"{path}: missing; the baseline's folder is made by keep-baseline")
    kept, now = json.loads(path.read_text()), _model_hashes(cfg, work)
    stale = [m for m in MODELS if kept.get(m) != now[m]]
    if stale:
        raise SystemExit(f"{baseline}: measured with other models than today's reference ({', '.join(stale)}); "
                         "remake it (keep-baseline)")


def _predict(folder: Path) -> dict:
    path = folder / "select" / "predict.csv"
    if not path.exists():
        raise SystemExit(f"{path}: missing (select_recipe.py --work {path.parent} predict ...)")
    return {r["model"]: r for r in read_rows(path, PREDICT_COLUMNS)}


def paired_difference(a: np.ndarray, b: np.ndarray, episodes: np.ndarray, n_boot: int, seed: int, name) -> tuple:
    """(mean, lo, hi) of mean(a) - mean(b) over the same items, 95 % bootstrap over their episodes."""
    from flowmo.stats import episode_resamples, percentile_interval

    draws, inv = episode_resamples(episodes, n_boot, seed, name)
    per = np.zeros((draws.shape[1], 3))
    np.add.at(per, inv, np.stack([a, b, np.ones_like(a)], axis=1))
    boot = draws @ per
    diff = boot[:, 0] / boot[:, 2] - boot[:, 1] / boot[:, 2]
    return (float(a.mean() - b.mean()), *percentile_interval(diff))


def _responses(cfg: dict, folder: Path) -> dict:
    from flowmo.plan.ladder import RESPONSE_COLUMNS, response_horizons, response_stats

    horizons = response_horizons(int(cfg["plan"]["planner"]["horizon"]))
    K, n_boot, seed = int(cfg["plan"]["planner"]["candidates"]), int(cfg["eval"]["bootstrap"]), int(cfg["seed"])
    out = {}
    for m in MODELS:
        path = folder / f"response-{m}.csv"
        if not path.exists():
            continue
        rows = read_rows(path, RESPONSE_COLUMNS)
        for b in BOATS:
            mine = [r for r in rows if r["boat"] == b]
            out[(m, b)] = (response_stats(mine, horizons, K, n_boot, seed, ("ladder", m, b)), mine)
    return out


def paired_explained(ref: list[dict], cand: list[dict], h: int, n_boot: int, seed: int, name) -> tuple | None:
    """(change, lo, hi) of the explained share at ``h``, candidate minus reference, over the same decisions
    (task, flow, episode, step), 95 % bootstrap over their episodes; None where the decisions differ."""
    from flowmo.stats import episode_resamples, percentile_interval

    def at(rows):
        return {(r["task"], r["flow"], r["episode"], r["t"]): r for r in rows if int(r["h"]) == h}

    a, b = at(ref), at(cand)
    if a.keys() != b.keys():
        return None
    keys = sorted(a)
    cols = np.array([[float(x[k][c]) for x in (a, b) for c in ("ee", "dd")] for k in keys])
    draws, inv = episode_resamples([f"{k[0]}/{k[1]}/{k[2]}" for k in keys], n_boot, seed, name)
    per = np.zeros((draws.shape[1], 4))
    np.add.at(per, inv, cols)

    def change(sums):
        return sums[..., 0] / sums[..., 1] - sums[..., 2] / sums[..., 3]  # (1 - ee_c/dd_c) - (1 - ee_r/dd_r)

    return (float(change(per.sum(axis=0))), *percentile_interval(change(draws @ per)))


def report(cfg: dict, work: Path, candidate: str, baseline: Path = STORED) -> str:
    """The rule's two conditions and the response, ``candidate`` (under ``work``) against the baseline's
    measurements (``baseline``: ``keep-baseline``'s folder)."""
    from flowmo.stats import mcnemar

    if candidate == BASELINE:
        raise SystemExit(f"report compares a candidate with the baseline; {BASELINE} is the baseline")
    check_baseline(cfg, work, baseline)
    folders = {BASELINE: baseline, candidate: work / candidate}

    n_boot, seed = int(cfg["eval"]["bootstrap"]), int(cfg["seed"])
    lines = [f"# The data candidate {candidate} against the reference's models (PROTOCOL 25's rule)", "",
             f"Profile: `{candidate_profile(candidate).relative_to(ROOT)}`, every model retrained on it with the "
             "default's recipe.", "", "## 1. Held-out error on the validation split (the default's)", "",
             "| model | pos@1 | pos@20 [95 %] | pos@60 | heading@1 | pos@20 change [95 %, paired] | worse beyond "
             "the interval |", "|---" * 7 + "|"]
    ref, cand = _predict(baseline), _predict(work / candidate)
    cond1 = True
    for m in MODELS:
        for who, table in ((BASELINE, ref), (candidate, cand)):
            r = table[m]
            lines.append(f"| {m} ({who}) | {float(r['pos1']):.3f} | {float(r['pos20']):.3f} "
                         f"[{float(r['pos20_lo']):.3f}, {float(r['pos20_hi']):.3f}] | {float(r['pos60']):.3f} | "
                         f"{float(r['heading1']):.3f} |" + (" | |" if who == BASELINE else ""))
        a, b = (np.load(folders[who] / "select" / f"pos20-{snapshot(cfg, m)}.npz") for who in (candidate, BASELINE))
        if not np.array_equal(a["episode"], b["episode"]):
            raise SystemExit(f"{m}: the candidate's and the baseline's held-out windows differ")
        d = paired_difference(a["pos20"], b["pos20"], a["episode"], n_boot, seed, ("data-candidate", m))
        worse = float(cand[m]["pos20"]) > float(ref[m]["pos20_hi"])
        cond1 &= not worse
        lines[-1] += f" {d[0]:+.3f} [{d[1]:+.3f}, {d[2]:+.3f}] | {'yes' if worse else 'no'} |"
    lines += ["", "## 2. Validation planning, pooled over the four learned methods (exact McNemar, paired)", "",
              "| boat | reference | candidate | won / lost | p | routes (twin) |", "|---" * 6 + "|"]
    base = {m: _plans(baseline, m) for m in MODELS}
    runs = {m: _plans(work / candidate, m) for m in MODELS}
    for m in MODELS:
        if [(r["boat"], r["task"], r["flow"], r["episode"]) for r in base[m]] != \
                [(r["boat"], r["task"], r["flow"], r["episode"]) for r in runs[m]]:
            raise SystemExit(f"{m}: the candidate's validation episodes are not the baseline's")
    tests = {}
    for b in BOATS:
        x = np.concatenate([successes(runs[m], b) for m in MODELS])
        y = np.concatenate([successes(base[m], b) for m in MODELS])
        tests[b] = t = mcnemar(x, y)
        routes = "" if b != "twin" else " -> ".join(
            str(np.concatenate([successes(v[m], b, ROUTES) for m in MODELS]).sum()) for v in (base, runs))
        lines.append(f"| {b} | {rate_text(y.sum(), len(y))} | {rate_text(x.sum(), len(x))} | {t['a_only']} / "
                     f"{t['b_only']} | {t['p']:.3f} | {routes} |")
    tasks = cfg["plan"]["tasks"]
    lines += ["", "Per method, twin (of 40: " + ", ".join(tasks) + "), McNemar p; triangle (of 40):", "",
              "| method | reference twin | candidate twin | p | reference triangle | candidate triangle |",
              "|---" * 6 + "|"]
    for m in MODELS:
        per = [" (" + ", ".join(str(successes(v[m], "twin", (t_,)).sum()) for t_ in tasks) + ")" for v in (base, runs)]
        p = mcnemar(successes(runs[m], "twin"), successes(base[m], "twin"))["p"]
        lines.append(f"| {m} | {successes(base[m], 'twin').sum()}{per[0]} | {successes(runs[m], 'twin').sum()}{per[1]} "
                     f"| {p:.3f} | {successes(base[m], 'triangle').sum()} | {successes(runs[m], 'triangle').sum()} |")
    resp_ref, resp_cand = _responses(cfg, baseline), _responses(cfg, work / candidate)
    lines += ["", "## 3. The differential response on the grid's own states (the reference's learned cells)", "",
              "| model | boat | h | gain: reference / candidate | explained share | explained share change "
              "[95 %, paired] | rank correlation |", "|---" * 7 + "|"]
    for m in MODELS:
        for b in BOATS:
            if (m, b) not in resp_ref or (m, b) not in resp_cand:
                continue
            (ref_stats, ref_rows), (cand_stats, cand_rows) = resp_ref[(m, b)], resp_cand[(m, b)]
            for h, s in ref_stats.items():
                c = cand_stats[h]
                cells = [" / ".join(f"{x[k][0]:.2f} [{x[k][1]:.2f}, {x[k][2]:.2f}]" for x in (s, c))
                         for k in ("gain", "explained", "rank")]
                d = paired_explained(ref_rows, cand_rows, h, n_boot, seed, ("data-candidate-response", m, b, h))
                cells.insert(2, "decisions differ" if d is None else f"{d[0]:+.2f} [{d[1]:+.2f}, {d[2]:+.2f}]")
                lines.append(f"| {m} | {b} | {h} | " + " | ".join(cells) + " |")
    up = tests["twin"]["p"] < 0.05 and tests["twin"]["a_only"] > tests["twin"]["b_only"]
    down = tests["triangle"]["p"] < 0.05 and tests["triangle"]["b_only"] > tests["triangle"]["a_only"]
    verdict = "passes" if cond1 and up and not down else "does not pass"
    why = [w for w, bad in (("a model's pos@20 worse beyond its interval", not cond1),
                            ("the twin not up by the McNemar test", not up),
                            ("the triangle down by the McNemar test", down)) if bad]
    lines += ["", f"Verdict: {candidate} {verdict}" + (f" ({'; '.join(why)})." if why else ".")]
    text = "\n".join(lines) + "\n"
    (work / f"report-{candidate}.md").write_text(text)
    return text


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    profile_option(ap)
    ap.add_argument("--work", type=Path, required=True, help="folder of the candidates' folders")
    ap.add_argument("--candidate", required=True, help=f"a name of candidates/*.yaml, or {BASELINE}")
    ap.add_argument("--method", choices=MODELS)
    ap.add_argument("--cells", type=Path, default=ROOT / "results" / "plan",
                    help="a default run's plan folder, whose learned cells' trajectories are replayed")
    ap.add_argument("--base-plans", type=Path, help="keep-baseline: plan_candidates.py's folder holding the "
                    "baseline's plan-base-<method>.csv")
    ap.add_argument("--baseline", type=Path, default=STORED, help="the baseline's measurements: report reads "
                    "them, keep-baseline writes them (default: the stored baseline, %(default)s)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("step", choices=("data", "response", "keep-baseline", "report"))
    args = ap.parse_args()
    if args.step == "data":
        data(args.profile, args.work, args.candidate)
        return
    cfg = load_profiles(args.profile)
    if args.step == "keep-baseline":
        if args.base_plans is None or args.candidate != BASELINE:
            raise SystemExit(f"keep-baseline needs --candidate {BASELINE} and --base-plans")
        keep_baseline(cfg, args.work, args.base_plans, args.baseline)
        return
    if args.step == "report":
        print(report(cfg, args.work, args.candidate, args.baseline), end="")
        return
    import torch

    torch.set_num_threads(args.threads)
    if args.method is None:
        raise SystemExit("response needs --method")
    response(cfg, args.work, args.candidate, args.method, args.cells)


if __name__ == "__main__":
    main()
