import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from flowmo import stats as _stats
from flowmo.config import REPO_ROOT, default_config
from flowmo.device import REQUIRE_CUDA_VARIABLE

TEST_PROFILE = REPO_ROOT / "config" / "test.yaml"
#: The test profile with its training cut to a few steps (tests/quick.yaml): for the runs that test the
#: workflow's machinery rather than what the models learn. As `--configfile` arguments.
QUICK_OVERLAY = Path(__file__).parent / "quick.yaml"
QUICK_PROFILE = (str(TEST_PROFILE), str(QUICK_OVERLAY))
#: Each profile a test reads, as the files merged over config/config.yaml.
PROFILES = {"default": (), "test": (TEST_PROFILE,), "quick": (TEST_PROFILE, QUICK_OVERLAY),
            "paper": (REPO_ROOT / "config" / "paper.yaml",)}


def profile(name: str = "test") -> dict:
    """A profile's whole config (``PROFILES``), merged over config/config.yaml and validated: a fresh copy."""
    from flowmo.config import DEFAULT_CONFIG_PATH, load

    return load([DEFAULT_CONFIG_PATH, *PROFILES[name]])


#: A workdir whose run came from a copy of the checkout names that copy in this file.
REPO_MARK = ".flowmo-repo"


def _repo(workdir: Path) -> Path:
    mark = Path(workdir) / REPO_MARK
    return Path(mark.read_text()) if mark.exists() else REPO_ROOT


def snakemake_as_user(workdir: Path, *args) -> list:
    """Snakemake on the checkout copy's workflow in ``workdir``, as a user runs it (the workflow profile read)."""
    snakefile = _repo(workdir) / "workflow" / "Snakefile"
    return [sys.executable, "-m", "snakemake", "-s", str(snakefile), "-d", str(workdir), *args]


def snakemake_cmd(workdir: Path, *args) -> list:
    """A Snakemake run of the checkout copy's workflow in ``workdir``. Its rate limiter is Snakemake's default
    (100 jobs per 1 s) rather than the workflow profile's 1000 per 10 s: the tests' runs are short, and at a
    10 s timespan each would wait up to 10 s for its last timer before exiting."""
    return snakemake_as_user(workdir, "--cores", "2", "--max-jobs-per-timespan", "100/1s", *args)


def snakemake_env(workdir: Path) -> dict:
    """The environment of a run: the package imported from the copy the workdir's run came from."""
    return dict(os.environ, PYTHONPATH=str(_repo(workdir) / "src"))


def snakemake(workdir: Path, *args, check=True, env=None):
    """A Snakemake run (snakemake_cmd) in ``workdir``; ``env``: variables over snakemake_env's."""
    proc = subprocess.run(snakemake_cmd(workdir, *args), capture_output=True, text=True,
                          env={**snakemake_env(workdir), **(env or {})})
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def checkout_copy(dst: Path) -> Path:
    """A copy of the checkout's files (what git tracks, and what it does not ignore): tests that edit the code
    edit a copy, never the checkout."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO_ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = REPO_ROOT / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    return dst


#: Set (to anything) to keep the suite from installing anything with apt: where TeX Live or SLURM is missing,
#: the paper's test and the SLURM test then skip, saying why, and everything else runs as usual.
NO_INSTALL = "FLOWMO_TESTS_NO_INSTALL"

#: The system tools some tests need, each with the commands that show it present, the test file that needs it,
#: and how the suite installs it (Debian's packages, with apt as root). A workflow run reads the machine's tools
#: (without latexmk, `all` skips the paper's PDF), so every run of one suite must see the same ones: the suite
#: installs what its selected tests need once, when collection ends and before any test runs, never during a test.
SYSTEM_TOOLS = {
    "TeX Live": (("latexmk", "pdftotext", "pdfinfo"), "test_paper.py",
                 [["bash", str(REPO_ROOT / "install.sh"), "--paper"]]),
    "SLURM": (("slurmctld", "slurmd", "sbatch", "squeue", "munged"), "test_slurm.py",
              [["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "slurm-wlm", "munge"]]),
}

#: Each of SYSTEM_TOOLS that is missing after the session's installs, with why: the tests that need it skip.
MISSING_TOOLS: dict[str, str] = {}


def _tools_present(name: str) -> bool:
    return all(shutil.which(cmd) for cmd in SYSTEM_TOOLS[name][0])


def _install_tools(name: str, say) -> str | None:
    """Install ``name`` where it is missing; None once it is present, else why it is not."""
    if _tools_present(name):
        return None
    if os.environ.get(NO_INSTALL):
        return f"{name} is not installed, and {NO_INSTALL} is set"
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return f"{name} is not installed, and installing it needs apt as root"
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in SYSTEM_TOOLS[name][2]:
        say(f"flowmo tests: installing {name} before any test runs: {' '.join(cmd)}")
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            return f"{name} could not be installed here: `{' '.join(cmd)}` failed: {proc.stderr.strip()[-400:]}"
    return None if _tools_present(name) else f"{name} is still missing after its install"


def pytest_collection_finish(session):
    """Install, once and before the first test, the system tools that the selected tests need."""
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    say = reporter.write_line if reporter is not None else print
    selected = {Path(str(item.fspath)).name for item in session.items}
    for name, (_, test_file, _) in SYSTEM_TOOLS.items():
        if test_file in selected:
            reason = _install_tools(name, say)
            if reason is not None:
                MISSING_TOOLS[name] = reason


def require_tools(name: str) -> None:
    """Skip the calling test, saying why, where ``name`` (of SYSTEM_TOOLS) is missing after the session's
    installs."""
    if name in MISSING_TOOLS or not _tools_present(name):
        pytest.skip(MISSING_TOOLS.get(name, f"{name} is not installed"))


#: Set (to anything) by the test of other CPU kernel paths, which reruns the numeric unit tests in a child
#: pytest: there the tests that need a workflow run skip rather than start one.
UNIT_ONLY = "FLOWMO_TESTS_UNIT_ONLY"


#: The fixtures that run the workflow: a test that uses one, directly or through another fixture, is marked
#: ``pipeline`` (``pytest -m "not pipeline"`` runs the unit tests alone); the tests that run the workflow or
#: the package end to end in processes of their own carry the mark themselves.
WORKFLOW_FIXTURES = {"workdir", "quick_workdir"}


def pytest_collection_modifyitems(items):
    for item in items:
        if WORKFLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.pipeline)


def _skip_in_unit_only_runs():
    if os.environ.get(UNIT_ONLY):
        pytest.skip(f"{UNIT_ONLY} is set: this run repeats the numeric unit tests on another kernel path")


@pytest.fixture(scope="session")
def workdir(tmp_path_factory):
    """One uninterrupted `snakemake all` of the test profile, shared by the workflow tests, run from a copy of
    the checkout (so a test may edit the copy's code)."""
    _skip_in_unit_only_runs()
    repo = checkout_copy(tmp_path_factory.mktemp("checkout"))
    wd = tmp_path_factory.mktemp("workflow")
    (wd / REPO_MARK).write_text(str(repo))
    proc = snakemake(wd, "all", "--configfile", str(TEST_PROFILE))
    (wd / "run.out").write_text(proc.stdout)
    return wd


#: The workstation profile (one GPU job at a time).
GPU_PROFILE = REPO_ROOT / "profiles" / "gpu"


def rule_threads(rule: str) -> int:
    """The ``threads:`` of ``rule`` in the workflow's rule files."""
    for smk in (REPO_ROOT / "workflow" / "rules").glob("*.smk"):
        m = re.search(rf"^( *)rule {rule}:\n(?:(?!^ *rule ).*\n)*?\1    threads: (\d+)$", smk.read_text(), re.M)
        if m:
            return int(m.group(2))
        if rule in workflow_rules().get(smk.stem, ()):  # the anonymous rule (``name:``) of that file
            m = re.search(r"^rule:\n(?:(?!^rule).*\n)*?    threads: (\d+)$", smk.read_text(), re.M)
            if m:
                return int(m.group(1))
    raise AssertionError(f"rule {rule} has no threads: in workflow/rules")


@pytest.fixture(scope="session")
def quick_workdir(tmp_path_factory):
    """One uninterrupted `snakemake all` of the quick profile (QUICK_PROFILE) from the checkout: the reference
    that the killed-and-resumed run and the SLURM run must equal byte for byte. It runs through the workstation
    profile (profiles/gpu) with its one GPU, a resource only (nothing here has a GPU: FLOWMO_REQUIRE_CUDA=0 lets
    its torch jobs run on the CPU), and every rule at its own thread count: its outputs must be a plain run's (the
    killed runs are plain), and Snakemake's records of it show how the GPU jobs were scheduled
    (tests/test_gpu_profile.py)."""
    _skip_in_unit_only_runs()
    wd = tmp_path_factory.mktemp("quick")
    rules = yaml.safe_load((GPU_PROFILE / "config.yaml").read_text())["set-threads"]
    snakemake(wd, "all", "--configfile", *QUICK_PROFILE, "--profile", str(GPU_PROFILE),
              "--set-threads", *(f"{rule}={rule_threads(rule)}" for rule in rules), env={REQUIRE_CUDA_VARIABLE: "0"})
    return wd


@pytest.fixture
def cfg():
    return default_config()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


#: float32's unit roundoff, 2^-24 (flowmo.stats): the largest relative error of one correctly rounded operation.
UNIT_ROUNDOFF_32 = _stats.UNIT_ROUNDOFF_32


def _flat64(x) -> np.ndarray:
    """A tensor, an array, a number, or a dict or sequence of them, as one flat float64 array (a dict's values in
    its key order)."""
    if isinstance(x, dict):
        return _flat64(list(x.values()))
    if isinstance(x, (list, tuple)):
        return np.concatenate([_flat64(v) for v in x]) if x else np.zeros(0)
    if hasattr(x, "detach"):
        x = x.detach().cpu().double().numpy()
    return np.asarray(x, dtype=np.float64).ravel()


def order_tolerance(reference, exact, false_alarm=1e-6, growth=2.0) -> tuple[float, float]:
    """The largest 2-norm distance to ``exact`` that another summation order of ``reference``'s float32
    computation may have: ``(tolerance, effective sample size)``. Used by ``assert_order_close``; see there."""
    from scipy.stats import f as fisher

    r, x = _flat64(reference), _flat64(exact)
    e2 = (r - x) ** 2
    floor = UNIT_ROUNDOFF_32 * float(np.sqrt((x ** 2).sum()))
    if e2.sum() == 0:
        return floor, 0.0
    n_eff = float(e2.sum() ** 2 / (e2 ** 2).sum())
    factor = float(np.sqrt(growth * fisher.ppf(1 - false_alarm, n_eff, n_eff)))
    return factor * float(np.sqrt(e2.sum())) + floor, n_eff


def assert_order_close(variant, reference, exact, what: str, false_alarm=1e-6, growth=2.0):
    """Assert that ``variant``, a float32 result computed in another order of its sums than ``reference`` (the
    same float32 computation in the order taken as the reference: the whole batch, one thread, the CPU), is as
    close to ``exact`` (the same computation in float64) as float32 rounding lets it be. Each may be a tensor, an
    array, a number, or a dict or list of them (pooled: a model's gradients, say).

    Why no fixed ``rtol``/``atol``: splitting a batch, a thread count, a vector width or another BLAS kernel
    changes the order of float32 sums, and a sum's rounding error is up to ``n u`` times the sum of its terms'
    magnitudes (Higham, *Accuracy and Stability of Numerical Algorithms*, 2002, eq. 4.4), not of its result: an
    element whose terms nearly cancel moves by many times ``rtol`` of itself, and by how much depends on the
    CPU's kernels. A tolerance read off one machine's run fails on another. The tolerance here is this machine's
    own float32 rounding of this computation, measured in the same run: the reference order's distance to the
    float64 result, ``e_r = reference - exact``.

    The derivation. Under the probabilistic model of rounding (Higham 2002, sec. 2.8; Higham and Mary, SIAM J.
    Sci. Comput. 41, 2019) the rounding errors of the individual operations are independent and of mean zero,
    so an element's error in either order is a sum of like terms, about normal, with a spread set by the
    magnitudes summed, which both orders share. Another order changes which terms meet first, and may add
    roundings (a split batch adds one accumulation per part); ``growth`` = 2 lets the variant's error variance
    be up to twice the reference's, as if it rounded every operation twice. The squared 2-norms of the two
    error vectors are then sums of squares of normals of like spreads, and their ratio follows Fisher's F
    distribution with ``n`` and ``n`` degrees of freedom, ``n`` the effective number of independent errors,
    estimated from ``e_r`` as ``(sum e_r^2)^2 / sum e_r^4`` (like normal errors give a third of their count, on
    the safe side; one element that dominates, a near-cancellation, gives about 1). So

        ||variant - exact||_2 <= sqrt(growth * F^-1(1 - false_alarm; n, n)) * ||e_r||_2 + u ||exact||_2

    fails by chance with probability at most ``false_alarm`` (1e-6: some 60 such checks in a suite run, the
    reruns on other kernel paths included, so one false failure in some 15,000 runs of it). The last term,
    float32's storage rounding of the exact result, keeps the bound from being zero where the reference
    happens to be exact. For a vector of many like errors the factor is near sqrt(2) (1.6 at n = 1,000, 9 at
    n = 10); for a single number it is huge (9e5 at n = 1: the ratio of two normals is Cauchy-distributed),
    since one rounding error says little about another, so a single number is best compared pooled with
    others. A real error (a micro-batch weighed wrongly, a window
    lost) is some orders of magnitude above the tolerance of a vector.

    What it assumes: the two orders round alike, as splitting a batch, a thread count or a reduction's
    blocking do, both on the same kernels. A variant that rounds far more often along each chain than its
    reference (one term after another against numpy's pairwise sum: ten times the error) fails it, rightly:
    it is less accurate. So the reference is always computed in the same run, on the same kernel path.
    """
    v, x = _flat64(variant), _flat64(exact)
    assert v.shape == x.shape, f"{what}: {v.shape} elements against {x.shape}"
    tol, n_eff = order_tolerance(reference, exact, false_alarm, growth)
    dist = float(np.sqrt(((v - x) ** 2).sum()))
    ref = float(np.sqrt(((_flat64(reference) - x) ** 2).sum()))
    worst = int(np.argmax(np.abs(v - x))) if v.size else 0
    assert dist <= tol, (
        f"{what}: {dist:.3e} from the float64 result (2-norm), above the float32 rounding tolerance {tol:.3e}: "
        f"the reference order is {ref:.3e} from it over {n_eff:.1f} effective elements; the farthest element, "
        f"{worst}, is {v[worst]!r} against {x[worst]!r}")
    return dist, tol


def widened(batch: dict) -> dict:
    """A window batch with its float tensors as float64 (frames and indices as they are)."""
    return {k: v.double() if v.is_floating_point() else v for k, v in batch.items()}


class Float64Batches:
    """A window batcher whose float tensors come as float64: the exact reference of a training step."""

    def __init__(self, batcher):
        self.batcher = batcher

    def batch(self, windows, offsets):
        return widened(self.batcher.batch(windows, offsets))


def step_windows(ds, horizon: int):
    """The ten windows the tests' single training steps take: every 37th of the split's windows."""
    from flowmo.windows import window_index

    return window_index(ds.n_episodes, ds.steps, horizon)[::37][:10]


def one_step(name, cfg, batcher, windows, micro, exact=False):
    """One AdamW step of a freshly built model from fixed seeds: its loss with its terms and the model's
    auxiliary terms, its gradients, updated weights and the generator's state after it. ``exact``: the same
    step in float64, from the same float32 initial weights and the same random draws (drawn in float32, then
    widened), on the CPU. The model runs on the batcher's device; gradients and weights come back on the CPU."""
    import torch

    from flowmo.models import build, model_section
    from flowmo.train import train_step

    torch.manual_seed(7)
    net = build(name, model_section(cfg, name)).to(batcher.device)
    net.train()
    if exact:
        torch.manual_seed(11)
        noise = net.training_noise(len(windows), cfg["windows"]["horizon"])
        net.double()
        net.training_noise = lambda n, h: None if noise is None else noise.double()
        batcher = Float64Batches(batcher)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    torch.manual_seed(11)
    loss, terms, aux = train_step(net, opt, batcher, windows, cfg["train"]["loss"], 0.0, name, 0, micro)
    scalars = [float(loss), *(float(terms[k]) for k in sorted(terms)), *(float(aux[k]) for k in sorted(aux))]
    grads = {k: p.grad.detach().cpu().clone() for k, p in net.named_parameters()}
    weights = {k: p.detach().cpu().clone() for k, p in net.named_parameters()}
    return scalars, grads, weights, torch.get_rng_state(), opt.param_groups[0]


@pytest.fixture(scope="session")
def tiny_models(workdir):
    """The test profile's config, training data and four trained models, from the workflow run the suite shares."""

    cfg = profile("test")
    return cfg, workdir / "results" / "data" / "train", workdir / "results" / "models"


# ---- the planning tests' shared inputs ----------------------------------------------------------------------

#: The three strong flow families of the planning tests' fixed episodes.
FLOOR_FLOWS = ("uniform", "vortex", "shear")


def floor_episodes(boat, per_cell):
    """A fixed small set: the default profile's first ``per_cell`` episodes of every task in three flow
    families (the grid's own paired episodes)."""
    from flowmo.config import default_config
    from flowmo.names import TASKS
    from flowmo.plan.cell import grid_episodes

    return grid_episodes(default_config(), boat, TASKS, FLOOR_FLOWS, per_cell)[:3]


def planner_settings_with(**budget):
    """The default profile's planner settings with ``budget`` changed."""
    from flowmo.config import default_config
    from flowmo.plan.cell import planner_settings

    return planner_settings({**default_config()["plan"]["planner"], **budget})[0]


def workflow_rules() -> dict[str, set[str]]:
    """The rule names each workflow/rules/<stage>.smk (and the Snakefile) defines, read from its text: ``rule
    NAME:``, and for a file with an anonymous ``rule:`` (named by ``name:``), the stage names its shapes give
    (``stage="NAME"``)."""
    out = {}
    for path in [*sorted((REPO_ROOT / "workflow" / "rules").glob("*.smk")), REPO_ROOT / "workflow" / "Snakefile"]:
        text = path.read_text()
        names = set(re.findall(r"^ *rule (\w+):", text, re.M))
        if re.search(r"^rule:$", text, re.M):
            names |= set(re.findall(r'^\s+stage="(\w+)"', text, re.M))
        out[path.stem] = names
    return out

