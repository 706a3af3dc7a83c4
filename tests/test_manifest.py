"""The run manifest (flowmo.manifest, results/manifest.json): the checkout's commit and state, the config files
and profile, the machine's CPU and GPUs, the versions and each model's training device. On temporary git
repositories, planted /proc/cpuinfo texts and small model files written as training writes them: no workflow
run."""

import hashlib
import json
import os
import platform
import re
import shutil
import subprocess
from importlib import metadata

import pytest
import torch
from conftest import TEST_PROFILE, profile

import flowmo.io
import flowmo.manifest as manifest
from flowmo.checkpoints import CKPT_FORMAT, MODEL_FORMAT, VERSION, CheckpointError, load_model, made_with, save
from flowmo.config import DEFAULT_CONFIG_PATH, REPO_ROOT, write_run_config
from flowmo.device import describe_device
from flowmo.manifest import (
    FORMAT,
    _cpuinfo,
    build_manifest,
    machine,
    manifest_text,
    models,
    profile_files,
    repository,
    software,
    write_manifest,
)
from flowmo.models import build, model_section


def _env() -> dict:
    return {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}


def git(root, *args) -> str:
    """git in ``root`` with a test identity, whatever the caller's git environment."""
    proc = subprocess.run(["git", "-C", str(root), "-c", "user.name=Flowmo Tests", "-c", "user.email=tests@flowmo",
                           "-c", "commit.gpgsign=false", *args], capture_output=True, text=True, env=_env())
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def git_repo(root, files=None):
    """A git repository at ``root`` with ``files`` ({relative path: text}) committed, results/ ignored."""
    root.mkdir(parents=True, exist_ok=True)
    git(root, "init", "-q")
    for rel, text in {".gitignore": "/results/\n/.snakemake/\n", "a.txt": "a\n", **(files or {})}.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    git(root, "add", "-A")
    git(root, "commit", "-q", "-m", "planted")
    return root


# ---- repository -------------------------------------------------------------------------------------------------

def test_a_clean_checkout_records_its_commit(tmp_path):
    repo = git_repo(tmp_path / "repo")
    (repo / "results").mkdir()
    (repo / "results" / "claims.csv").write_text("ignored\n")  # what git ignores leaves it clean
    assert repository(repo) == {"commit": git(repo, "rev-parse", "HEAD"), "clean": True, "changes": [],
                                "reason": None}
    assert re.fullmatch(r"[0-9a-f]{40}", repository(repo)["commit"])


def test_an_untracked_or_modified_file_makes_the_checkout_unclean_and_is_listed(tmp_path):
    repo = git_repo(tmp_path / "repo")
    head = git(repo, "rev-parse", "HEAD")
    (repo / "new.txt").write_text("new\n")
    assert repository(repo) == {"commit": head, "clean": False, "changes": ["?? new.txt"], "reason": None}
    (repo / "a.txt").write_text("changed\n")
    assert repository(repo)["changes"] == [" M a.txt", "?? new.txt"]
    (repo / "new.txt").unlink()
    git(repo, "add", "a.txt")
    got = repository(repo)
    assert (got["clean"], got["changes"], got["commit"]) == (False, ["M  a.txt"], head)
    git(repo, "commit", "-q", "-m", "second")
    got = repository(repo)
    assert got["clean"] is True and got["commit"] == git(repo, "rev-parse", "HEAD") != head


def test_the_checkout_is_read_with_its_own_git_not_the_callers(tmp_path, monkeypatch):
    repo, other = git_repo(tmp_path / "repo"), git_repo(tmp_path / "other", {"b.txt": "b\n"})
    monkeypatch.setenv("GIT_DIR", str(other / ".git"))
    monkeypatch.setenv("GIT_WORK_TREE", str(other))
    assert repository(repo)["commit"] == git(repo, "rev-parse", "HEAD") != git(other, "rev-parse", "HEAD")


def _no_commit(reason):
    return {"commit": None, "clean": None, "changes": None, "reason": reason}


def test_a_folder_that_is_no_git_checkout_has_no_commit_and_says_why(tmp_path):
    if subprocess.run(["git", "-C", str(tmp_path), "rev-parse"], capture_output=True, env=_env()).returncode == 0:
        pytest.skip(f"the temporary folder {tmp_path} lies inside a git repository")
    plain = tmp_path / "copy"
    plain.mkdir()
    assert repository(plain) == _no_commit("not a git checkout")


def test_a_folder_inside_another_repository_has_no_commit_and_names_that_repository(tmp_path):
    repo = git_repo(tmp_path / "repo")
    nested = repo / "unpacked" / "flowmo"
    nested.mkdir(parents=True)
    got = repository(nested)
    assert (got["commit"], got["clean"], got["changes"]) == (None, None, None)
    assert got["reason"] == f"not a git checkout of its own: it lies inside the git repository {repo.resolve()}"


def test_a_repository_without_a_commit_or_without_git_has_no_commit(tmp_path, monkeypatch):
    empty = tmp_path / "empty"
    empty.mkdir()
    git(empty, "init", "-q")
    assert repository(empty) == _no_commit("the git checkout has no commit yet")
    repo = git_repo(tmp_path / "repo")
    monkeypatch.setattr(manifest.shutil, "which", lambda name: None)
    assert repository(repo) == _no_commit("git is not installed")


# ---- the machine ------------------------------------------------------------------------------------------------

X86 = """processor\t: 0
vendor_id\t: GenuineIntel
model name\t: Planted Xeon @ 2.50GHz
cpu MHz\t\t: 2445.414
bogomips\t: 4890.82
flags\t\t: fpu vme pae sse sse2 ssse3 sse4_1 sse4_2 avx avx2 fma f16c avx512f avx512bw avx512_vnni amx_tile pae
vmx flags\t: vnmi preemption_timer
bugs\t\t: spectre_v1

processor\t: 1
vendor_id\t: GenuineIntel
model name\t: Another Model
flags\t\t: fpu sse sse2
"""
X86_VECTOR = ["amx_tile", "avx", "avx2", "avx512_vnni", "avx512bw", "avx512f", "f16c", "fma", "sse", "sse2", "sse4_1",
              "sse4_2", "ssse3"]
ARM = """processor\t: 0
BogoMIPS\t: 50.00
Features\t: fp asimd evtstrm aes pmull sha1 sha2 crc32 atomics sve
CPU implementer\t: 0x41
CPU architecture: 8

processor\t: 1
Features\t: fp
"""


def planted(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_cpuinfo_reads_the_first_processors_model_and_flags(tmp_path):
    name, flags = _cpuinfo(planted(tmp_path, "x86", X86))
    assert name == "Planted Xeon @ 2.50GHz"
    assert flags == sorted({"fpu", "vme", "pae", *X86_VECTOR})  # sorted, once each; not "vmx flags" or "bugs"
    assert _cpuinfo(planted(tmp_path, "arm", ARM)) == (None, sorted("fp asimd evtstrm aes pmull sha1 sha2 crc32 "
                                                                    "atomics sve".split()))
    assert _cpuinfo(planted(tmp_path, "arm-named", "Hardware\t: Planted SoC\n" + ARM))[0] == "Planted SoC"
    assert _cpuinfo(tmp_path / "missing") == (None, None)


def test_machine_flags_avx2_and_avx512_from_cpuinfo(tmp_path):
    m = machine(planted(tmp_path, "x86", X86), cpufreq=tmp_path / "no-cpufreq")
    assert (m["cpu"], m["avx2"], m["avx512"], m["vector_flags"]) == ("Planted Xeon @ 2.50GHz", True, True, X86_VECTOR)
    assert m["cores"] == os.cpu_count() and m["system"] == platform.system() and m["arch"] == platform.machine()
    assert m["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    avx2_only = machine(planted(tmp_path, "avx2", X86.replace(" avx512f", "")), cpufreq=tmp_path / "no-cpufreq")
    assert (avx2_only["avx2"], avx2_only["avx512"]) == (True, False)  # avx512bw alone is not AVX-512 Foundation
    assert (m["cpu_mhz"], m["avx512_bf16"]) == (2445, False)  # half the BogoMIPS: the nominal clock, not the moment's
    (tmp_path / "max_freq").write_text("2600000\n")
    assert machine(planted(tmp_path, "x86", X86), cpufreq=tmp_path / "max_freq")["cpu_mhz"] == 2600  # cpufreq's
    bf16 = machine(planted(tmp_path, "bf16", X86.replace(" amx_tile", " avx512_bf16 amx_tile", 1)))
    assert bf16["avx512_bf16"] is True and "avx512_bf16" in bf16["vector_flags"]
    arm = machine(planted(tmp_path, "arm", ARM), cpufreq=tmp_path / "no-cpufreq")
    assert (arm["avx2"], arm["avx512"], arm["vector_flags"]) == (False, False, ["asimd", "sve"])
    assert arm["cpu"]  # no model name in the file: the platform's
    assert arm["cpu_mhz"] is None  # an ARM cpuinfo gives no clock
    none = machine(tmp_path / "missing", cpufreq=tmp_path / "no-cpufreq")
    assert (none["avx2"], none["avx512"], none["vector_flags"], none["cpu_mhz"]) == (None, None, None, None)


def test_the_software_names_the_kernels_builds():
    s = software()
    assert s["torch"] == torch.__version__ and s["torch_cuda"] == torch.version.cuda
    assert s["torch_blas"] in torch.__config__.show() and s["numpy_blas"]


def test_the_gpus_seen_by_nvidia_smi_are_listed_where_torch_sees_none(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(manifest, "_nvidia_smi", lambda: [("Planted GPU", "550.54"), ("Planted GPU", "550.54")])
    assert manifest.gpus() == [{"name": "Planted GPU", "driver": "550.54", "cuda": None}] * 2
    monkeypatch.setattr(manifest, "_nvidia_smi", lambda: [])
    assert manifest.gpus() is None


def test_software_has_the_python_torch_numpy_snakemake_and_flowmo_versions():
    got = software()
    assert set(got) == {"python", "torch", "numpy", "snakemake", "flowmo", "torch_blas", "torch_cuda", "numpy_blas"}
    assert got["python"] == platform.python_version()
    assert got["torch"] == torch.__version__
    import numpy

    assert got["numpy"] == numpy.__version__
    assert got["snakemake"] == metadata.version("snakemake") and got["flowmo"] == metadata.version("flowmo")
    versions = {k: v for k, v in got.items() if k in ("python", "torch", "numpy", "snakemake", "flowmo")}
    assert all(isinstance(v, str) and re.match(r"\d+\.\d+", v) for v in versions.values()), got


# ---- the profile's files ----------------------------------------------------------------------------------------

def test_profile_files_put_the_snakefiles_configfile_first_then_the_command_lines(tmp_path):
    """Snakemake lists the command line's --configfile files first and the Snakefile's configfile: after them;
    they merge the other way round. Each is named relative to the repository, however it was spelled."""
    root = tmp_path / "repo"
    (root / "config").mkdir(parents=True)
    (root / "workflow").mkdir()
    for name in ("config.yaml", "test.yaml", "seeds.yaml"):
        (root / "config" / name).write_text("{}\n")
    own = str(root / "workflow" / ".." / "config" / "config.yaml")
    test, seeds = root / "config" / "test.yaml", str(root / "config" / "seeds.yaml")
    assert profile_files([own], [], root) == ["config/config.yaml"]
    assert profile_files([test, own], [test], root) == ["config/config.yaml", "config/test.yaml"]
    assert profile_files([seeds, str(test), own], [seeds, str(test)], root) == \
        ["config/config.yaml", "config/seeds.yaml", "config/test.yaml"]
    outside = tmp_path / "elsewhere" / "mine.yaml"
    assert profile_files([str(outside), own], [str(outside)], root) == ["config/config.yaml", str(outside.resolve())]
    # the real workflow's files, as the Snakefile names its own
    real = REPO_ROOT / "workflow" / ".." / "config" / "config.yaml"
    assert profile_files([TEST_PROFILE, real], [TEST_PROFILE]) == ["config/config.yaml", "config/test.yaml"]


# ---- the models -------------------------------------------------------------------------------------------------

def model_file(path, name, cfg, train_seed=0, step=3):
    """A model file as ``flowmo.train`` saves one at the end of training (a freshly built model's weights)."""
    torch.manual_seed(0)
    net = build(name, model_section(cfg, name))
    save({"format": MODEL_FORMAT, "version": VERSION, "model": name, **made_with(cfg, name), "fingerprint": "0" * 64,
          **({"train_seed": int(train_seed)} if train_seed else {}), "step": step, "n_params": 1,
          "trained_on": describe_device("cpu"), "model_state": net.state_dict()}, path)
    return path


@pytest.fixture(scope="module")
def profile_cfg():
    return profile("test")


def test_models_read_each_model_files_model_seed_steps_and_training_device(tmp_path, profile_cfg):
    a = model_file(tmp_path / "models" / "flowmo.pt", "flowmo", profile_cfg, step=7)
    b = model_file(tmp_path / "seed2" / "models" / "lewm.pt", "lewm", profile_cfg, train_seed=2, step=5)
    load_model(a, "flowmo", profile_cfg)  # a model file evaluation accepts
    load_model(b, "lewm", profile_cfg)
    device = describe_device("cpu")
    assert device.endswith(("thread", "threads"))
    got = models({"flowmo": a, "lewm_seed2": str(b)})
    sha = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (a, b)}
    assert got == {str(a): {"model": "flowmo", "train_seed": 0, "step": 7, "trained_on": device, "sha256": sha[a]},
                   str(b): {"model": "lewm", "train_seed": 2, "step": 5, "trained_on": device, "sha256": sha[b]}}
    assert list(got) == sorted(got)
    resume = tmp_path / "ckpt.pt"
    save({"format": CKPT_FORMAT, "version": VERSION, "model": "flowmo", "step": 1}, resume)
    with pytest.raises(CheckpointError, match="not a flowmo-model file"):
        models({"flowmo": resume})


# ---- the manifest -----------------------------------------------------------------------------------------------

@pytest.fixture
def checkout(tmp_path, monkeypatch, profile_cfg):
    """A committed checkout holding the test profile's config files (results/ and .snakemake/ ignored), with a
    run config and a model file of the test profile, as the claims rule sees them; the working directory."""
    repo = git_repo(tmp_path / "checkout", {"config/config.yaml": DEFAULT_CONFIG_PATH.read_text(),
                                            "config/test.yaml": TEST_PROFILE.read_text()})
    run_config = write_run_config(profile_cfg, repo / ".snakemake" / "flowmo")
    model_file(repo / "results" / "models" / "flowmo.pt", "flowmo", profile_cfg)
    monkeypatch.chdir(repo)
    return repo, run_config


FILES = ("config/config.yaml", "config/test.yaml")


def _keys_sorted(pairs):
    keys = [k for k, _ in pairs]
    assert keys == sorted(keys), keys
    return dict(pairs)


def test_the_manifest_text_is_the_same_bytes_for_the_same_inputs(checkout, tmp_path):
    repo, run_config = checkout
    cpuinfo = planted(tmp_path, "cpuinfo", X86)

    def text():
        return manifest_text(build_manifest(*FILES, run_config=run_config, repo=repo, cpuinfo=cpuinfo,
                                            flowmo="results/models/flowmo.pt"))
    first = text()
    assert text() == first
    m = json.loads(first, object_pairs_hook=_keys_sorted)  # every object's keys sorted
    assert first == json.dumps(m, indent=2, sort_keys=True) + "\n"
    assert manifest_text({"b": 1, "a": {"d": 1, "c": 2}}) == manifest_text({"a": {"c": 2, "d": 1}, "b": 1})
    # no time, and no path outside the repository
    assert not re.search(r"\d{4}-\d\d-\d\d|\d\d:\d\d:\d\d", first)
    assert str(tmp_path) not in first and str(repo.resolve()) not in first
    assert (m["format"], m["version"]) == (FORMAT, manifest.VERSION)
    assert set(m) == {"format", "version", "repository", "profile", "machine", "software", "code", "models"}
    assert m["repository"] == {"commit": git(repo, "rev-parse", "HEAD"), "clean": True, "changes": [], "reason": None}
    assert m["profile"] == {"name": "test", "files": list(FILES), "fingerprint": run_config.stem.split("-", 1)[1],
                            "files_give_fingerprint": True, "training_seeds": [0]}
    assert m["machine"]["cpu"] == "Planted Xeon @ 2.50GHz" and m["machine"]["avx512"] is True
    model_sha = hashlib.sha256((repo / "results/models/flowmo.pt").read_bytes()).hexdigest()
    assert m["models"] == {"results/models/flowmo.pt": {"model": "flowmo", "train_seed": 0, "step": 3,
                                                        "trained_on": describe_device("cpu"), "sha256": model_sha}}
    # the code: the tracked files of src, workflow and config (here the two config files), each hashed
    assert m["code"]["folders"] == ["src", "workflow", "config"]
    assert m["code"]["files"] == {f: hashlib.sha256((repo / f).read_bytes()).hexdigest() for f in FILES}


def test_the_code_hash_names_each_file_that_differs_from_the_checkout(checkout):
    repo, _ = checkout
    recorded = manifest.code(repo)
    assert manifest.code_differences(recorded, repo) == {"changed": [], "missing": [], "added": []}
    (repo / "config/test.yaml").write_text((repo / "config/test.yaml").read_text() + "# edited\n")
    (repo / "config/config.yaml").unlink()
    (repo / "workflow").mkdir()
    (repo / "workflow/Snakefile").write_text("# new\n")
    git(repo, "add", "-A")
    assert manifest.code_differences(recorded, repo) == {"changed": ["config/test.yaml"],
                                                        "missing": ["config/config.yaml"],
                                                        "added": ["workflow/Snakefile"]}
    assert manifest.code(repo)["sha256"] != recorded["sha256"]
    # an untracked file is not code, in a git checkout; outside one, every file below the folders is
    (repo / "src").mkdir()
    (repo / "src/scratch.py").write_text("x = 1\n")
    assert "src/scratch.py" not in manifest.code(repo)["files"]
    shutil.rmtree(repo / ".git")
    assert "src/scratch.py" in manifest.code(repo)["files"]


def test_the_header_lines_name_commit_profile_machine_and_code(checkout, tmp_path):
    repo, run_config = checkout
    m = build_manifest(*FILES, run_config=run_config, repo=repo, cpuinfo=planted(tmp_path, "cpuinfo", X86),
                       flowmo="results/models/flowmo.pt")
    lines = manifest.header_lines(m)
    assert lines[0] == f"- commit: `{git(repo, 'rev-parse', 'HEAD')[:12]}` (clean tree)"
    assert lines[1].startswith("- profile: test (config/config.yaml + config/test.yaml), training seeds 0")
    assert lines[2].startswith("- machine: Planted Xeon @ 2.50GHz") and "cores" in lines[2]
    assert lines[-1] == f"- code: 2 files of src, workflow, config, sha256 `{m['code']['sha256'][:12]}`"


def test_the_profile_says_whether_its_files_give_the_run_config(checkout):
    repo, run_config = checkout
    got = manifest.profile(run_config, ["config/config.yaml"], repo)
    assert (got["name"], got["files_give_fingerprint"]) == ("test", False)  # a --config change, say
    assert manifest.profile(run_config, [], repo)["files_give_fingerprint"] is None


def test_write_manifest_writes_the_manifest_and_returns_its_summary_line(checkout):
    repo, run_config = checkout
    out = repo / "results" / "manifest.json"
    line = write_manifest(*FILES, manifest=out, run_config=run_config, repo=repo, flowmo="results/models/flowmo.pt")
    text = out.read_text()
    m = json.loads(text)
    assert text == manifest_text(m)
    head, fingerprint = git(repo, "rev-parse", "HEAD"), run_config.stem.split("-", 1)[1]
    assert line.startswith(f"Manifest: commit {head[:12]} (clean); profile test (config/config.yaml + "
                           f"config/test.yaml, config {fingerprint}); {m['machine']['cpu']}, "
                           f"{m['machine']['cores']} cores, ")
    assert line.endswith(f"; torch {torch.__version__}")
    # written again (its own file ignored by git): the same bytes, and no temporary file left beside it
    write_manifest(*FILES, manifest=out, run_config=run_config, repo=repo, flowmo="results/models/flowmo.pt")
    assert out.read_text() == text
    assert sorted(p.name for p in out.parent.iterdir()) == ["manifest.json", "models"]
    (repo / "a.txt").write_text("changed\n")
    line = write_manifest(*FILES, manifest=out, run_config=run_config, repo=repo, flowmo="results/models/flowmo.pt")
    assert f"commit {head[:12]} (with changes)" in line and json.loads(out.read_text())["repository"]["changes"] == \
        [" M a.txt"]


def test_write_manifest_leaves_the_old_manifest_whole_when_the_write_fails(checkout, monkeypatch):
    repo, run_config = checkout
    out = repo / "results" / "manifest.json"
    out.write_text("the previous manifest\n")

    def fail(src, dst):
        raise OSError("disk full")
    monkeypatch.setattr(flowmo.io.os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_manifest(*FILES, manifest=out, run_config=run_config, repo=repo)
    assert out.read_text() == "the previous manifest\n"
    assert sorted(p.name for p in out.parent.iterdir()) == ["manifest.json", "models"]  # no temporary file


def test_a_manifest_written_outside_a_checkout_says_why_it_has_no_commit(checkout, tmp_path):
    _, run_config = checkout
    if subprocess.run(["git", "-C", str(tmp_path), "rev-parse"], capture_output=True, env=_env()).returncode == 0:
        pytest.skip(f"the temporary folder {tmp_path} lies inside a git repository")
    copy = tmp_path / "copy"  # an unpacked archive of the checkout, say
    (copy / "config").mkdir(parents=True)
    shutil.copy(DEFAULT_CONFIG_PATH, copy / "config" / "config.yaml")
    shutil.copy(TEST_PROFILE, copy / "config" / "test.yaml")
    out = copy / "results" / "manifest.json"
    line = write_manifest(*FILES, manifest=out, run_config=run_config, repo=copy)
    assert line.startswith("Manifest: no commit (not a git checkout); profile test")
    assert json.loads(out.read_text())["repository"] == _no_commit("not a git checkout")
