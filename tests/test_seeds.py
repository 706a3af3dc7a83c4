"""Training seeds (``train.seeds``): each model trained, evaluated and planned once per seed, as separate cached
jobs, and the claims check's intervals over seeds, then episodes (``flowmo.stats.two_level``)."""

import shutil

import pytest
import torch
import yaml
from conftest import QUICK_PROFILE, snakemake
from test_resilience import outputs

from flowmo.errors import FlowmoError
from flowmo.names import MODELS, seed_dir, seed_of
from flowmo.probes import seed_files

#: The one-seed run's files that the second seed changes: the probes and the claims pool the seeds, the
#: numbers, the probe table and the paper print them, and the run's manifest names its profile and every model.
POOLED = ("results/eval/probes.csv", "results/tables/probes.", "results/claims.", "paper/generated/numbers.tex",
          "paper/flowmo-wm.pdf", "results/manifest.json", "results/summary.md")


def test_seed_folders_round_trip():
    assert seed_dir(0) == "results" and seed_dir(3) == "results/seeds/3"
    assert all(seed_of(seed_dir(s)) == s for s in (0, 1, 12))


def test_probe_model_keys_name_the_seed_and_refuse_what_is_not_one():
    files = seed_files({"flowmo": "a.pt", "flowmo/2": "c.pt", "flowmo/1": "b.pt", "lewm": "d.pt"})
    assert files == {"flowmo": {0: "a.pt", 1: "b.pt", 2: "c.pt"}, "lewm": {0: "d.pt"}}
    assert list(files["flowmo"]) == [0, 1, 2], "in seed order"
    for bad, match in (({"flowmo/x": "a.pt"}, "NAME or NAME/SEED"), ({"flowmo/0": "a.pt"}, "NAME or NAME/SEED"),
                       ({"flowmo/1": "a.pt"}, "not of seed 0")):
        with pytest.raises(FlowmoError, match=match):
            seed_files(bad)


def test_a_second_training_seed_runs_only_its_own_jobs_and_what_pools_the_seeds(quick_workdir, tmp_path_factory):
    """A finished one-seed run (the quick profile's, copied with its files' times and Snakemake's records) given
    a second training seed: seed 1's models are trained, evaluated and planned, what pools the seeds is remade,
    and no job of seed 0 reruns (a seed added later costs only its own jobs), so its files keep their bytes and
    their times."""
    # beside the original, so the code's paths, which Snakemake records relative to the workdir, read the same
    wd = tmp_path_factory.mktemp("seeds")
    shutil.copytree(quick_workdir, wd, symlinks=True, dirs_exist_ok=True)  # copy2: each file's time kept
    one = outputs(quick_workdir)  # the one-seed run's files, by name, as the copy holds them
    written = {k: (wd / k).stat().st_mtime_ns for k in one}
    two = tmp_path_factory.mktemp("profile") / "two_seeds.yaml"
    two.write_text(yaml.safe_dump({"train": {"seeds": [0, 1]}}))
    snakemake(wd, "all", "--configfile", *QUICK_PROFILE, str(two))
    seed1 = wd / "results" / "seeds" / "1"
    for m in MODELS:  # seed 1 trained each model anew: its own weights, its own record of the seed
        a = torch.load(wd / "results" / "models" / f"{m}.pt", weights_only=True)
        b = torch.load(seed1 / "models" / f"{m}.pt", weights_only=True)
        assert b["train_seed"] == 1 and "train_seed" not in a and a["fingerprint"] != b["fingerprint"], m
        assert any(not torch.equal(a["model_state"][k], b["model_state"][k]) for k in a["model_state"]), m
        assert (seed1 / "eval" / "errors" / f"{m}.npz").exists(), m
    assert (seed1 / "eval" / "errors" / "ablation.npz").exists()
    assert (seed1 / "plan" / "episodes.csv").read_text().count("\n") == \
        (wd / "results" / "plan" / "episodes.csv").read_text().count("\n"), "seed 1 plans the same grid"
    claims = (wd / "results" / "claims.md").read_text()
    assert claims.startswith("# Claims (profile: custom; 2 training seeds): ")
    assert "2 training seeds (0, 1): every bootstrap interval of a learned model or planner resamples the seeds" \
        in claims
    # seed 0's files are the one-seed run's, byte for byte; only what pools the seeds differs
    both = outputs(wd)
    same = [k for k in one if not k.startswith(POOLED)]
    assert not [k for k in same if both.get(k) != one[k]], "seed 0's outputs changed with a second seed"
    rerun = [k for k in same if (wd / k).stat().st_mtime_ns != written[k]]
    assert not rerun, f"a second seed reran seed 0's jobs: {rerun[:5]}"
    assert [k for k in one if k.startswith(POOLED) and both.get(k) != one[k]], "nothing pooled the second seed"
