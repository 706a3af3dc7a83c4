"""Train one model at a recipe candidate and keep its model file at several step counts (by hand).

The recipe study of PROTOCOL 18: ``flowmo.train.train`` itself, at the profile's settings with
``train.batch`` and ``train.steps`` changed, one thread (as the workflow trains), and at every
``--every``-th step a model file written exactly as a run of that many steps writes it. Under the default's
constant learning rate the first N steps of a longer run are the N-step run, so one training gives a
whole learning curve of candidates (``--check`` compares a snapshot with a workflow's own model file).

    .venv/bin/python studies/recipe/train_recipes.py --model flowmo --batch 32 --steps 4000 --every 800 \\
        --data results/data --out /tmp/recipes
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

import torch

from flowmo.checkpoints import MODEL_FORMAT, fingerprint, load_checkpoint, save
from flowmo.config import REPO_ROOT
from flowmo.data import load_dataset
from flowmo.device import resolve_device
from flowmo.models import MODELS
from flowmo.train import model_record, train

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, profile_option


def snapshot_name(model: str, batch: int, steps: int) -> str:
    return f"{model}-b{batch}-s{steps}.pt"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=MODELS, required=True)
    profile_option(ap)
    ap.add_argument("--data", default=str(REPO_ROOT / "results" / "data"), help="folder of the train split")
    ap.add_argument("--batch", type=int, required=True)
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--every", type=int, required=True, help="steps between model files")
    ap.add_argument("--out", required=True, help="folder of the model files and the metrics CSV")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--check", help="a workflow model file that one snapshot must equal, weight for weight")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = load_profiles(args.profile)
    cfg["train"]["batch"], cfg["train"]["steps"] = args.batch, args.steps
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = load_dataset(f"{args.data}/train", expect={"split": "train"}).manifest
    device = resolve_device(cfg["train"]["device"], "train.device")
    t0 = time.perf_counter()

    def on_step(done, net):
        at = copy.deepcopy(cfg)
        at["train"]["steps"] = done
        net.eval()
        save(model_record(net, args.model, at, fingerprint(args.model, at, manifest), device),
             out / snapshot_name(args.model, args.batch, done))
        net.train()
        print(f"{args.model} batch {args.batch}: step {done} written ({time.perf_counter() - t0:.0f} s)", flush=True)

    with tempfile.TemporaryDirectory(prefix="train_recipes-") as tmp:
        train(args.model, cfg, f"{args.data}/train", f"{tmp}/final.pt",
              out / f"{args.model}-b{args.batch}.metrics.csv", f"{tmp}/ckpt", log=print, every=args.every,
              on_step=on_step)
    if args.check:
        ref = load_checkpoint(args.check, MODEL_FORMAT)
        mine = load_checkpoint(out / snapshot_name(args.model, args.batch, int(ref["step"])), MODEL_FORMAT)
        same = ref["fingerprint"] == mine["fingerprint"] and all(
            torch.equal(ref["model_state"][k], mine["model_state"][k]) for k in ref["model_state"])
        print(f"{args.model}: snapshot at step {ref['step']} {'equals' if same else 'DIFFERS FROM'} {args.check}")


if __name__ == "__main__":
    main()
