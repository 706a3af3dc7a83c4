"""A reference rebuilt from a run (`flowmo reference`), a run from a reference's models (`train.from`), and the
estimate against a reference (`flowmo estimate`): end to end on the test profile's run, and the refusals of a
reference's model that is missing, changed or made for another profile."""

import hashlib
import json
import shutil

import pytest
from conftest import REPO_MARK, TEST_PROFILE, _repo, profile, snakemake
from test_manifest import model_file

from flowmo.cli import main as flowmo
from flowmo.compare import REFERENCE_EXTRA, REFERENCE_FILES, reference_paths
from flowmo.config import REPO_ROOT, merge
from flowmo.estimate import read_runs, read_units, unit_names
from flowmo.manifest import code
from flowmo.names import MODELS
from flowmo.train import TrainingError, install_model


@pytest.fixture(scope="module")
def rebuilt(workdir, tmp_path_factory):
    """`flowmo reference` on the test profile's run: the reference folder."""
    ref = tmp_path_factory.mktemp("refs") / "test"
    assert flowmo(["reference", str(workdir / "results"), str(ref), "--wall", "5:00", "--date", "2026-12-24"]) == 0
    return ref


def test_a_reference_holds_every_summary_the_run_made_and_its_models_with_their_hashes(workdir, rebuilt):
    run = workdir / "results"
    kept = reference_paths(run)
    assert [rel for rel in kept if rel in (*REFERENCE_FILES, *REFERENCE_EXTRA)] == [
        *REFERENCE_FILES, *(rel for rel in REFERENCE_EXTRA if (run / rel).is_file())]
    assert {rel for rel in REFERENCE_EXTRA if not (run / rel).is_file()} == set(), "the test profile makes them all"
    manifest = json.loads((rebuilt / "manifest.json").read_text())
    for m in MODELS:
        data = (rebuilt / "models" / f"{m}.pt").read_bytes()
        assert data == (run / "models" / f"{m}.pt").read_bytes()
        assert manifest["models"][f"results/models/{m}.pt"]["sha256"] == hashlib.sha256(data).hexdigest()
        assert (rebuilt / "models" / f"{m}.metrics.csv").is_file()
    assert manifest["code"]["files"] == code(_repo(workdir))["files"]
    assert set(read_units(rebuilt / "units.csv")) == set(unit_names())
    assert [r["wall_s"] for r in read_runs(rebuilt.parent / "runs.csv")] == ["300"]


def test_the_estimate_against_a_reference_of_this_machine_projects_its_run(rebuilt, capsys):
    """On the reference's own machine every unit's ratio is near 1 and the projection near the run's wall time."""
    assert flowmo(["estimate", "--reference", str(rebuilt), "--configfile", str(REPO_ROOT / "config/config.yaml"),
                   str(TEST_PROFILE)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert not any("did not time" in line for line in out)
    ratios = [float(line.split()[-1]) for line in out if line.split() and line.split()[0] in unit_names()]
    assert len(ratios) == len(unit_names()) and all(0.2 < r < 5 for r in ratios), out
    projected = next(line for line in out if line.startswith("projected wall time here on 2 cores: "))
    assert 1 <= int(projected.split(": ")[1].split(" min")[0]) <= 25, projected


def test_a_run_from_the_references_models_makes_the_trained_runs_bytes(workdir, rebuilt, tmp_path):
    """The test profile from its own run's models (train.from): no training, and the downstream files (every
    model's prediction table, one learned cell of each model, the prediction summary) the bytes of the run that
    trained them. A whole default run from the reference's models is in reference/runs.csv."""
    wd = tmp_path / "from"
    wd.mkdir()
    (wd / REPO_MARK).write_text(str(_repo(workdir)))
    overlay = tmp_path / "from.yaml"
    overlay.write_text(f"train:\n  from: {rebuilt}\n")
    cells = [f"results/plan/{m}/twin/reach/none.csv" for m in MODELS]
    downstream = ["results/eval/prediction.csv", "results/eval/prediction_summary.csv", *cells,
                  *(f"results/models/{m}.pt" for m in MODELS)]
    snakemake(wd, *downstream, "--configfile", str(TEST_PROFILE), str(overlay))
    assert not (wd / "results" / "checkpoints").exists()
    for m in MODELS:
        log = (wd / "results" / "logs" / "train" / f"{m}.log").read_text()
        assert f"{m}: installed {rebuilt / 'models' / f'{m}.pt'}" in log
    for rel in downstream:
        assert (wd / rel).read_bytes() == (workdir / rel).read_bytes(), rel


def test_a_run_made_on_another_kind_of_machine_is_not_made_a_reference_here(workdir, tmp_path, capsys):
    other = tmp_path / "other"
    other.mkdir()
    m = json.loads((workdir / "results" / "manifest.json").read_text())
    m["machine"]["cpu_mhz"] = 1
    (other / "manifest.json").write_text(json.dumps(m))
    assert flowmo(["reference", str(other), str(tmp_path / "x")]) == 2
    assert "made on another kind of machine (cpu_mhz differ)" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


# ---- refusals of train.from, on a planted reference ----------------------------------------------------------------

@pytest.fixture
def planted(tmp_path):
    """A reference folder holding FlowMo-WM's model file of the test profile (500 steps), its metrics and a
    manifest recording its sha256; the profile's config with train.from naming it."""
    cfg = profile("test")
    ref = tmp_path / "ref"
    path = model_file(ref / "models" / "flowmo.pt", "flowmo", cfg, step=cfg["train"]["steps"])
    (ref / "models" / "flowmo.metrics.csv").write_text("step,loss\n0,1.0\n")
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    (ref / "manifest.json").write_text(json.dumps({"models": {"results/models/flowmo.pt": {
        "model": "flowmo", "train_seed": 0, "step": cfg["train"]["steps"], "sha256": sha}}}))
    return ref, merge(cfg, {"train": {"from": str(ref)}})


def test_install_model_copies_the_references_bytes(planted, tmp_path):
    ref, cfg = planted
    got = install_model("flowmo", cfg, tmp_path / "out.pt", tmp_path / "out.csv", log=lambda *a: None)
    assert (tmp_path / "out.pt").read_bytes() == (ref / "models" / "flowmo.pt").read_bytes()
    assert (tmp_path / "out.csv").read_bytes() == (ref / "models" / "flowmo.metrics.csv").read_bytes()
    assert got["sha256"] == hashlib.sha256((tmp_path / "out.pt").read_bytes()).hexdigest()


def _refused(cfg, match, tmp_path, model="flowmo", train_seed=0):
    with pytest.raises(TrainingError, match=match):
        install_model(model, cfg, tmp_path / "out.pt", tmp_path / "out.csv", train_seed=train_seed,
                      log=lambda *a: None)
    assert not (tmp_path / "out.pt").exists()


def test_a_missing_or_changed_model_file_is_refused_naming_it(planted, tmp_path):
    ref, cfg = planted
    _refused(cfg, "records no sha256 of lewm's model file", tmp_path, model="lewm")
    data = (ref / "models" / "flowmo.pt").read_bytes()
    (ref / "models" / "flowmo.pt").write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    _refused(cfg, f"{ref / 'models' / 'flowmo.pt'}: sha256 [0-9a-f]{{64}}, but .* records [0-9a-f]{{64}}: the file "
                  "was changed or damaged", tmp_path)
    (ref / "models" / "flowmo.pt").unlink()
    _refused(cfg, f"{ref / 'models' / 'flowmo.pt'}: missing", tmp_path)
    shutil.rmtree(ref)
    _refused(cfg, "no run manifest with its models", tmp_path)


def test_a_profile_of_other_sizes_or_steps_or_another_seed_is_refused_naming_both(planted, tmp_path):
    ref, cfg = planted
    size = cfg["render"]["size"]
    _refused(merge(cfg, {"render": {"size": size * 2}}), f"model made with image size {size}, but the config says "
                                                         f"{size * 2}", tmp_path)
    hidden = cfg["models"]["flowmo"]["drift_hidden"]
    wider = merge(cfg, {"models": {"flowmo": {"drift_hidden": hidden + 1}}})
    _refused(wider, "model made with architecture .* but the config says", tmp_path)
    steps = cfg["train"]["steps"]
    _refused(merge(cfg, {"train": {"steps": steps + 1}}), f"trained for {steps} steps, but the config says "
                                                          f"train.steps {steps + 1}", tmp_path)
    _refused(cfg, "keeps training seed 0's models only", tmp_path, train_seed=1)
