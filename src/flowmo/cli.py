"""The ``flowmo`` command: the verbs that the workflow's rules call (each also runs by hand).

Config comes either as the JSON of the sections a verb needs (what the rules
pass, so that a job reruns only when its own sections change) or as one or
more YAML profiles merged in order, for example::

    flowmo generate-dataset --split train --out results/data/train \\
        --configfile config/config.yaml --configfile config/paper.yaml
"""

from __future__ import annotations

import argparse
import json
import sys

from flowmo.config import ConfigError, load, validate
from flowmo.errors import FlowmoError
from flowmo.names import METHODS, MODELS


def _config(args, sections, partial=()) -> dict:
    if args.config_json and args.configfile:
        raise ConfigError("give either --config-json or --configfile, not both")
    if args.config_json:
        try:
            cfg = json.loads(args.config_json)
        except json.JSONDecodeError as e:
            raise ConfigError(f"--config-json is not valid JSON: {e}") from None
        return validate(cfg, sections, partial)
    if args.configfile:
        cfg = load(args.configfile)
        return {s: cfg[s] for s in sections}
    raise ConfigError("no config: give --config-json or --configfile (e.g. --configfile config/config.yaml)")


def _torch_threads(args) -> None:
    """Torch threads follow the rule's ``threads``; called by the verbs that use torch (and only those)."""
    if getattr(args, "threads", None):
        import torch

        torch.set_num_threads(args.threads)


def _log(message: str) -> None:
    print(message, flush=True)


def _model_config(args, sections, model: str) -> dict:
    """Sections for a job about one model: ``models`` may hold only that model's architecture."""
    cfg = _config(args, sections, partial=("models",))
    if model not in cfg["models"]:
        raise ConfigError(f"missing config key models.{model}")
    return cfg


def _add_config_args(p):
    p.add_argument("--threads", type=int, default=None,
                   help="torch threads (the rule's `threads`; default: torch's own choice)")
    p.add_argument("--config-json", help="JSON of the config sections this verb needs (what the rules pass)")
    p.add_argument("--configfile", action="append", default=[],
                   help="YAML profile; repeat to merge in order (config/config.yaml first)")


def cmd_generate_dataset(args) -> None:
    from flowmo.data import generate_dataset

    cfg = _config(args, ("seed", "sim", "data"))
    generate_dataset(cfg, args.split, args.out, log=_log)


def cmd_train(args) -> None:
    _torch_threads(args)
    from flowmo.train import train

    cfg = _model_config(args, ("seed", "render", "windows", "models", "train"), args.model)
    train(args.model, cfg, args.data, args.out, args.metrics, args.checkpoints, log=_log)


def cmd_params(args) -> None:
    _torch_threads(args)
    from flowmo.io import atomic_write_text
    from flowmo.models import LABELS, PAPER_PARAMS, build, n_params
    from flowmo.train import model_section

    cfg = _config(args, ("models",))
    lines = ["model,label,params,paper_params,rel_diff_pct"]
    for m in MODELS:
        n = n_params(build(m, model_section(cfg, m)))
        lines.append(f"{m},{LABELS[m]},{n},{PAPER_PARAMS[m]},{100 * (n / PAPER_PARAMS[m] - 1):.3f}")
        print(lines[-1], flush=True)
    atomic_write_text(args.out, "\n".join(lines) + "\n")


EVAL_SECTIONS = ("seed", "render", "windows", "models", "train", "eval")


def cmd_evaluate(args) -> None:
    _torch_threads(args)
    from flowmo.evaluate import evaluate_model

    cfg = _model_config(args, EVAL_SECTIONS, args.model)
    evaluate_model(args.model, cfg, args.checkpoint, args.data, args.out, log=_log)


def cmd_gather_prediction(args) -> None:
    from flowmo.evaluate import gather_prediction

    gather_prediction(args.inputs, args.out, args.summary)


def cmd_ablation(args) -> None:
    _torch_threads(args)
    from flowmo.evaluate import ablation

    cfg = _model_config(args, EVAL_SECTIONS, "flowmo")
    ablation(cfg, args.checkpoint, args.data, args.out, log=_log)


def cmd_probes(args) -> None:
    _torch_threads(args)
    from flowmo.probes import run_probes

    if len(args.models) != len(args.checkpoints):
        raise ConfigError("give one --checkpoints file per --models name")
    cfg = _config(args, EVAL_SECTIONS)
    run_probes(cfg, dict(zip(args.models, args.checkpoints)), args.data, args.out, log=_log)


PLAN_SECTIONS = ("seed", "sim", "render", "plan")


def cmd_plan_cell(args) -> None:
    from flowmo.plan.cell import write_cell

    learned = args.method in MODELS
    cfg = _config(args, PLAN_SECTIONS if learned else ("seed", "sim", "plan"), partial=("plan",))
    if learned:
        _torch_threads(args)
    write_cell(cfg, args.method, args.boat, args.task, args.flow, args.out, args.trajectories,
               checkpoint=args.checkpoint, log=_log)


def cmd_summarize_plan(args) -> None:
    from flowmo.plan.cell import summarize

    print(summarize(args.inputs, args.out), end="", flush=True)


#: The table and figure modules of flowmo.figures that ``flowmo figure NAME`` builds, with the config
#: sections each needs (most read results files only).
FIGURES = {
    "planning_table": (), "ablation_table": (), "probe_table": (), "params_table": (),
    "prediction_success": (), "failure_by_flow": (), "qualitative_rollouts": ("seed", "sim", "plan"),
    "experimental_setup": ("seed", "sim"), "architecture": ("models",),
}


def _pairs(items, what) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise ConfigError(f"{what} {item!r} is not KEY=PATH")
        out[key] = value
    return out


def cmd_figure(args) -> None:
    import importlib

    ins, outs = _pairs(args.inputs, "--in"), _pairs(args.outputs, "--out")
    sections = FIGURES[args.name]
    kwargs = {**ins, **outs}
    if sections:
        kwargs["cfg"] = _config(args, sections, partial=("plan", "models"))
    if args.name == "qualitative_rollouts":
        kwargs = {"trajectories": {tuple(k.split("/")): v for k, v in ins.items()}, **outs, "cfg": kwargs["cfg"]}
    elif args.name == "architecture":
        _torch_threads(args)
    module = importlib.import_module(f"flowmo.figures.{args.name}")
    try:
        module.build(**kwargs)
    except TypeError as e:
        raise ConfigError(f"figure {args.name}: {e}") from None
    print(f"{args.name}: wrote {', '.join(outs.values())}", flush=True)


def cmd_paper_numbers(args) -> None:
    from flowmo.figures.numbers import write_numbers

    write_numbers(args.out, **_pairs(args.inputs, "--in"))


def cmd_claims(args) -> None:
    from flowmo.figures.claims import write_claims

    print(write_claims(args.csv, args.md, **_pairs(args.inputs, "--in")), flush=True)


def cmd_build_paper(args) -> None:
    from flowmo.paper import build_paper

    build_paper(args.tex, args.out)


def cmd_conda_env(args) -> None:
    from flowmo.condaenv import write_conda_env

    write_conda_env(args.lock, args.out)


def cmd_inspect_dataset(args) -> None:
    import numpy as np

    from flowmo.data import load_dataset

    ds = load_dataset(args.path)
    m = ds.manifest
    print(f"{ds.path}: verified, split {m['split']}, {m['n_episodes']} episodes x {m['steps']} steps, dt {m['dt']}")
    for name, meta in m["columns"].items():
        print(f"  {name:12s} {meta['dtype']:5s} {str(tuple(meta['shape'])):18s} {meta['description']}")
    for key in ("boat", "mode", "flow_family"):
        vocab = m["vocab"][key]
        counts = np.bincount(ds[key], minlength=len(vocab))
        print(f"  {key}: " + ", ".join(f"{v}={c}" for v, c in zip(vocab, counts)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flowmo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="verb", required=True)

    p = sub.add_parser("generate-dataset", help="simulate one split's episodes into a dataset directory")
    p.add_argument("--split", required=True, choices=("train", "test"))
    p.add_argument("--out", required=True, help="dataset directory to write (replaced atomically)")
    _add_config_args(p)
    p.set_defaults(fn=cmd_generate_dataset)

    p = sub.add_parser("train", help="train one world model on the training dataset")
    p.add_argument("--model", required=True, choices=MODELS)
    p.add_argument("--data", required=True, help="training dataset directory")
    p.add_argument("--out", required=True, help="trained model file (.pt)")
    p.add_argument("--metrics", required=True, help="metrics CSV")
    p.add_argument("--checkpoints", required=True, help="folder of resume checkpoints")
    _add_config_args(p)
    p.set_defaults(fn=cmd_train)

    p = sub.add_parser("params", help="parameter counts of the four models against the paper's")
    p.add_argument("--out", required=True, help="CSV to write")
    _add_config_args(p)
    p.set_defaults(fn=cmd_params)

    p = sub.add_parser("evaluate", help="open-loop prediction metrics of one model on the test windows")
    p.add_argument("--model", required=True, choices=MODELS)
    p.add_argument("--checkpoint", required=True, help="trained model file")
    p.add_argument("--data", required=True, help="test dataset directory")
    p.add_argument("--out", required=True, help="per-horizon CSV")
    _add_config_args(p)
    p.set_defaults(fn=cmd_evaluate)

    p = sub.add_parser("gather-prediction", help="all models' prediction CSVs into one, plus the summary")
    p.add_argument("inputs", nargs="+")
    p.add_argument("--out", required=True)
    p.add_argument("--summary", required=True)
    p.set_defaults(fn=cmd_gather_prediction)

    p = sub.add_parser("ablation", help="FlowMo-WM with inferred, zero and shuffled context")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    _add_config_args(p)
    p.set_defaults(fn=cmd_ablation)

    p = sub.add_parser("probes", help="frozen linear probes of the models' latents")
    p.add_argument("--models", nargs="+", required=True, choices=MODELS)
    p.add_argument("--checkpoints", nargs="+", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    _add_config_args(p)
    p.set_defaults(fn=cmd_probes)

    p = sub.add_parser("plan-cell", help="one planning-grid cell: a method's episodes for (boat, task, flow family)")
    p.add_argument("--method", required=True, choices=METHODS)
    p.add_argument("--boat", required=True)
    p.add_argument("--task", required=True)
    p.add_argument("--flow", required=True, help="flow family")
    p.add_argument("--checkpoint", help="trained model file (learned methods only)")
    p.add_argument("--out", required=True, help="per-episode CSV")
    p.add_argument("--trajectories", required=True, help="trajectories file (.npz)")
    _add_config_args(p)
    p.set_defaults(fn=cmd_plan_cell)

    p = sub.add_parser("summarize-plan", help="the planning grid's cell CSVs into the summary CSV")
    p.add_argument("inputs", nargs="+")
    p.add_argument("--out", required=True)
    p.set_defaults(fn=cmd_summarize_plan)

    p = sub.add_parser("figure", help="one table or figure of the paper from results files")
    p.add_argument("name", choices=sorted(FIGURES))
    p.add_argument("--in", dest="inputs", action="append", default=[], help="KEY=PATH of an input (repeat)")
    p.add_argument("--out", dest="outputs", action="append", default=[], help="KEY=PATH of an output (repeat)")
    _add_config_args(p)
    p.set_defaults(fn=cmd_figure)

    p = sub.add_parser("paper-numbers", help="every number of the paper's text as LaTeX macros")
    p.add_argument("--in", dest="inputs", action="append", default=[], help="KEY=PATH (repeat)")
    p.add_argument("--out", required=True)
    p.set_defaults(fn=cmd_paper_numbers)

    p = sub.add_parser("claims", help="check each of the paper's claims against the results")
    p.add_argument("--in", dest="inputs", action="append", default=[], help="KEY=PATH (repeat)")
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    p.set_defaults(fn=cmd_claims)

    p = sub.add_parser("build-paper", help="the paper's PDF with latexmk (where it is installed)")
    p.add_argument("--tex", required=True)
    p.add_argument("--out", required=True)
    p.set_defaults(fn=cmd_build_paper)

    p = sub.add_parser("conda-env", help="the rules' conda environment file from environment.lock")
    p.add_argument("--lock", default="environment.lock")
    p.add_argument("--out", default="workflow/envs/flowmo.yaml")
    p.set_defaults(fn=cmd_conda_env)

    p = sub.add_parser("inspect-dataset", help="verify a dataset against its manifest and summarize it")
    p.add_argument("path")
    p.set_defaults(fn=cmd_inspect_dataset)

    args = parser.parse_args(argv)
    try:
        args.fn(args)
    except FlowmoError as e:
        print(f"flowmo {args.verb}: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
