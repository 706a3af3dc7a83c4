"""The default recipe's selection (PROTOCOL 18): candidates scored on validation data alone (by hand).

Four steps, each writing under ``--work`` or reading what the others wrote there:

- ``predict FILE...``: each model file's open-loop error on the validation split (drawn like the test split
  from seeds of its own, ``flowmo.names.VALIDATION``; generated once into ``--work/validation``), on
  ``eval.windows`` windows drawn under their own name: pos@1, pos@20, pos@60 [m] and heading@1 [rad], with
  95 % episode-bootstrap intervals. One CSV row per file (``predict.csv``), per-window pos@20 in an npz.
- ``plan FILE...``: each learned method's success over the validation planning episodes, ``--episodes`` per
  (boat, task, flow family) cell, drawn from the namespace of their own (``flowmo.plan.cell.EPISODES``), all
  ten families of a (boat, task) planned together. One CSV per file (``plan-<file>.csv``).
- ``report --baseline-batch 32 --baseline-steps 1600``: the rule of PROTOCOL 18 applied to every candidate
  (the four models' files of one batch and step count, each planned), printed and written to ``report.md``;
  files scored but not planned are the learning curves' points.
- ``replanning --replan-every 10 --replan-every 5``: two replanning intervals' validation planning at the
  baseline's models (each planned first by ``plan`` at that interval), paired (PROTOCOL 16's rule).

Model files are named ``<model>-b<batch>-s<steps>.pt`` (``studies/recipe/train_recipes.py``). The CSVs are
read back by column name.

    .venv/bin/python studies/recipe/select_recipe.py --work /tmp/select predict /tmp/recipes/*.pt
    .venv/bin/python studies/recipe/select_recipe.py --work /tmp/select [--replan-every 5] plan /tmp/recipes/*-s1600.pt
    .venv/bin/python studies/recipe/select_recipe.py --work /tmp/select report
    .venv/bin/python studies/recipe/select_recipe.py --work /tmp/select replanning --replan-every 10 --replan-every 5
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

from flowmo.io import write_csv
from flowmo.names import BOATS, MODELS, VALIDATION

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, planning_options, read_rows

NAME = re.compile(r"^(?P<model>[a-z0-9]+)-b(?P<batch>\d+)-s(?P<steps>\d+)$")
PREDICT_COLUMNS = ("model", "batch", "steps", "pos1", "pos20", "pos20_lo", "pos20_hi", "pos60", "heading1",
                   "heading1_lo", "heading1_hi")
PLAN_COLUMNS = ("model", "batch", "steps", "boat", "task", "flow", "episode", "success", "final_distance")


def parse(path) -> dict:
    m = NAME.match(Path(path).stem)
    if not m or m["model"] not in MODELS:
        raise SystemExit(f"{path}: expected a model file named <model>-b<batch>-s<steps>.pt")
    return {"model": m["model"], "batch": int(m["batch"]), "steps": int(m["steps"])}


def validation_data(cfg: dict, work: Path):
    from flowmo.data import generate_dataset, load_dataset

    path = work / VALIDATION
    if not path.exists():
        generate_dataset(cfg, VALIDATION, path)
    return load_dataset(path, expect={"split": VALIDATION})


def predict(cfg: dict, work: Path, files) -> None:
    import torch

    from flowmo.evaluate import bootstrap, encode_all, eval_model, heading_error, position_error, rollout_all
    from flowmo.windows import WindowBatcher, draw_pool, window_index

    ds = validation_data(cfg, work)
    all_w = window_index(ds.n_episodes, ds.steps, cfg["windows"]["horizon"])
    windows = draw_pool(all_w, min(int(cfg["eval"]["windows"]), len(all_w)), cfg["seed"], f"eval/{VALIDATION}")
    batcher = WindowBatcher.for_config(ds, cfg, "cpu")
    chunk = int(cfg["eval"]["batch"])
    out = work / "predict.csv"
    rows = {(r["model"], r["batch"], r["steps"]): [r[c] for c in PREDICT_COLUMNS]
            for r in (read_rows(out, PREDICT_COLUMNS) if out.exists() else [])}
    for f in files:
        ident = parse(f)
        t0 = time.perf_counter()
        net = eval_model(cfg, ident["model"], f, batcher)
        with torch.no_grad():
            state, fut, target = encode_all(net, batcher, windows, chunk)
            pred = rollout_all(net, state, fut, chunk)
        pos, head = position_error(pred, target), heading_error(pred, target)
        values = np.stack([pos[:, 1], pos[:, 20], pos[:, 60], head[:, 1]], axis=1)
        mean, lo, hi = bootstrap(values, windows[:, 0], int(cfg["eval"]["bootstrap"]), cfg["seed"], VALIDATION)
        rows[(ident["model"], str(ident["batch"]), str(ident["steps"]))] = [
            ident["model"], ident["batch"], ident["steps"], *(f"{v:.4f}" for v in (
                mean[0], mean[1], lo[1], hi[1], mean[2], mean[3], lo[3], hi[3]))]
        np.savez_compressed(work / f"pos20-{Path(f).stem}.npz", pos20=pos[:, 20], episode=windows[:, 0])
        print(f"{Path(f).stem}: pos@1 {mean[0]:.3f}, pos@20 {mean[1]:.3f} [{lo[1]:.3f}, {hi[1]:.3f}], pos@60 "
              f"{mean[2]:.3f} m, heading@1 {mean[3]:.3f} rad ({time.perf_counter() - t0:.0f} s)", flush=True)
    write_csv(out, PREDICT_COLUMNS, [rows[k] for k in sorted(rows, key=lambda k: (k[0], int(k[1]), int(k[2])))])


def plan_file(work: Path, stem: str, replan_every: int, default: int) -> Path:
    return work / (f"plan-{stem}.csv" if replan_every == default else f"plan-{stem}-r{replan_every}.csv")


def plan(cfg: dict, work: Path, files, episodes: int, replan_every: int | None) -> None:
    from flowmo.plan.cell import run_learned_cells

    default = int(cfg["plan"]["planner"]["replan_every"])
    replan_every = default if replan_every is None else int(replan_every)
    cfg["plan"]["planner"]["replan_every"] = replan_every
    for f in files:
        ident = parse(f)
        t0, rows, won = time.perf_counter(), [], {b: [] for b in BOATS}
        for boat in BOATS:
            for task in cfg["plan"]["tasks"]:
                res = run_learned_cells(cfg, ident["model"], boat, task, cfg["plan"]["flows"], f, log=lambda *a: None,
                                        n=episodes, episodes="validation")
                for flow in cfg["plan"]["flows"]:
                    r = res[flow]
                    won[boat] += [int(x) for x in r["success"]]
                    rows += [[ident["model"], ident["batch"], ident["steps"], boat, task, flow, i,
                              int(r["success"][i]), f"{r['final_distance'][i]:.4f}"] for i in range(len(r["success"]))]
        write_csv(plan_file(work, Path(f).stem, replan_every, default), PLAN_COLUMNS, rows)
        by_boat = ", ".join(f"{b} {sum(won[b])}/{len(won[b])}" for b in BOATS)
        print(f"{Path(f).stem}: validation planning, replanning every {replan_every}: "
              f"{sum(map(sum, won.values()))}/{sum(map(len, won.values()))} ({by_boat}; "
              f"{time.perf_counter() - t0:.0f} s)", flush=True)


def successes(path) -> np.ndarray:
    """The success column of a ``plan`` CSV, episode by episode in the file's order (the pairing)."""
    return np.array([int(r["success"]) for r in read_rows(path, PLAN_COLUMNS)])


def report(work: Path, base: tuple[int, int]) -> str:
    """The rule of PROTOCOL 18 over every complete candidate; the report's text."""
    from flowmo.stats import mcnemar

    pred = {(r["model"], int(r["batch"]), int(r["steps"])): r for r in read_rows(work / "predict.csv", PREDICT_COLUMNS)}
    recipes = sorted({k[1:] for k in pred if all((m, *k[1:]) in pred for m in MODELS)})
    if base not in recipes:
        raise SystemExit(f"the baseline recipe (batch {base[0]}, {base[1]} steps) lacks a model's prediction")

    def success(model, recipe):
        path = work / f"plan-{model}-b{recipe[0]}-s{recipe[1]}.csv"
        return successes(path) if path.exists() else None

    base_mean = np.mean([float(pred[(m, *base)]["pos20"]) for m in MODELS])
    base_plan = np.concatenate([success(m, base) for m in MODELS])
    lines = ["| batch | steps | samples | " + " | ".join(f"{m} pos@20" for m in MODELS)
             + " | mean pos@20 | change | validation planning | McNemar p | passes |",
             "|" + "---|" * (len(MODELS) + 8)]
    passing = []
    for recipe in recipes:
        cols = [pred[(m, *recipe)] for m in MODELS]
        mean = np.mean([float(c["pos20"]) for c in cols])
        change = mean / base_mean - 1
        rises = [m for m, c in zip(MODELS, cols) if float(c["pos20"]) > float(pred[(m, *base)]["pos20_hi"])]
        plans = [success(m, recipe) for m in MODELS]
        if any(p is None for p in plans):
            verdict, test, plan_text = "a learning-curve point, not a candidate", None, "not planned"
        else:
            mine = np.concatenate(plans)
            test = mcnemar(mine, base_plan)
            falls = mine.sum() < base_plan.sum() and test["p"] < 0.05
            plan_text = f"{int(mine.sum())}/{len(mine)} ({' '.join(str(int(p.sum())) for p in plans)})"
            ok = recipe == base or (change <= -0.05 and not rises and not falls)
            verdict = "baseline" if recipe == base else ("yes" if ok else "no: " + ", ".join(
                ([f"mean pos@20 {change:+.1%}"] if change > -0.05 else []) + [f"{m} rises" for m in rises]
                + (["planning falls"] if falls else [])))
            if ok and recipe != base:
                passing.append((mean, recipe[0] * recipe[1], recipe))
        lines.append(f"| {recipe[0]} | {recipe[1]} | {recipe[0] * recipe[1]:,} | "
                     + " | ".join(f"{float(c['pos20']):.3f} [{float(c['pos20_lo']):.3f}, {float(c['pos20_hi']):.3f}]"
                                  for c in cols)
                     + f" | {mean:.3f} | {change:+.1%} | {plan_text} | "
                     + (f"{test['p']:.2f}" if test else "") + f" | {verdict} |")
    if passing:
        best = min(passing)[0]
        # a tie within 2 % of the lowest mean pos@20 goes to the cheapest (fewest samples, then steps)
        tied = [p for p in passing if p[0] <= best * 1.02]
        choice = min(tied, key=lambda p: (p[1], p[2][1]))[2]
        lines.append(f"\nChosen: batch {choice[0]}, {choice[1]} steps.")
    else:
        lines.append(f"\nNo candidate passes: the baseline (batch {base[0]}, {base[1]} steps) stays.")
    text = "\n".join(lines) + "\n"
    (work / "report.md").write_text(text)
    return text


def replanning(work: Path, recipe: tuple[int, int], every: tuple[int, int], default: int) -> str:
    """The learned methods' validation planning at two replanning intervals, paired episode by episode."""
    from flowmo.stats import mcnemar, wilson

    lines = [f"| model | every {every[0]} | every {every[1]} | McNemar p |", "|---|---|---|---|"]
    pooled = [[], []]
    for m in MODELS:
        stem = f"{m}-b{recipe[0]}-s{recipe[1]}"
        s = [successes(plan_file(work, stem, e, default)) for e in every]
        for i in (0, 1):
            pooled[i].append(s[i])
        lines.append(f"| {m} | {s[0].sum()}/{len(s[0])} | {s[1].sum()}/{len(s[1])} | {mcnemar(s[1], s[0])['p']:.3f} |")
    a, b = (np.concatenate(p) for p in pooled)
    lo, hi = zip(wilson(a.sum(), len(a)), wilson(b.sum(), len(b)))
    test = mcnemar(b, a)
    lines.append(f"| all four | {a.sum()}/{len(a)} [{100 * lo[0]:.1f}, {100 * hi[0]:.1f} %] | {b.sum()}/{len(b)} "
                 f"[{100 * lo[1]:.1f}, {100 * hi[1]:.1f} %] | {test['p']:.4f} ({test['a_only']} won, "
                 f"{test['b_only']} lost) |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    planning_options(ap, "folder of the validation split and the scores")
    ap.add_argument("--baseline-batch", type=int, default=32)
    ap.add_argument("--baseline-steps", type=int, default=1600)
    ap.add_argument("--replan-every", type=int, action="append", help="plan: the interval (default: the "
                    "profile's); replanning: the two compared (given twice)")
    ap.add_argument("step", choices=("predict", "plan", "report", "replanning"))
    ap.add_argument("files", nargs="*")
    args = ap.parse_args()
    cfg = load_profiles(args.profile)
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    if args.step != "report":
        import torch

        torch.set_num_threads(args.threads)
    if args.step == "predict":
        predict(cfg, work, args.files)
    elif args.step == "plan":
        plan(cfg, work, args.files, args.episodes, (args.replan_every or [None])[0])
    elif args.step == "replanning":
        print(replanning(work, (args.baseline_batch, args.baseline_steps), tuple(args.replan_every),
                         int(cfg["plan"]["planner"]["replan_every"])), end="")
    else:
        print(report(work, (args.baseline_batch, args.baseline_steps)), end="")


if __name__ == "__main__":
    main()
