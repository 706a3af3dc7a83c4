"""The tests' rule for float32 results computed in two orders (``conftest.assert_order_close``), and the
numeric unit tests rerun on another of the CPU's kernel paths.

A float32 result's last bits depend on the order of its sums, which the CPU's kernels choose (vector width,
blocking, FMA): the suite must pass on any x86-64 machine, not only on the one a tolerance was read off. So
the rule is checked here against sums whose rounding is known, and the tests that compare two orders are
rerun on other kernel paths of the same CPU (``KERNEL_PATHS``): torch's portable kernels instead of its
AVX2 or AVX-512 ones, and MKL and oneDNN held to SSE4.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import UNIT_ONLY, UNIT_ROUNDOFF_32, assert_order_close, order_tolerance


def sums(n_rows=400, n_terms=3000, seed=0):
    """Row sums of float32 terms that nearly cancel (mean 0: each sum is some 40 times smaller than the sum of
    its terms' magnitudes): in float64 (exact to float32's eyes), and in float32 in three orders of like
    rounding: one term after another, from the last term to the first, and in four parts summed so and then
    added (as a batch in micro-batches is)."""
    terms = np.random.default_rng(seed).standard_normal((n_rows, n_terms)).astype(np.float32)

    def running(cols):
        acc = np.zeros(n_rows, np.float32)
        for j in cols:
            acc += terms[:, j]
        return acc

    parts = [running(range(k, min(k + 750, n_terms))) for k in range(0, n_terms, 750)]
    split = parts[0]
    for p in parts[1:]:
        split = split + p
    return terms, terms.astype(np.float64).sum(1), running(range(n_terms)), running(range(n_terms)[::-1]), split


def test_another_summation_order_passes_and_a_real_error_fails():
    terms, exact, forward, backward, split = sums()
    pairwise = terms.sum(1, dtype=np.float32)  # numpy's pairwise sum: rounds far less, so it passes too
    for variant in (backward, split, pairwise):
        assert not np.array_equal(variant, forward), "another order rounds otherwise"
        assert_order_close(variant, forward, exact, "float32 sums in another order")
    assert np.abs(backward - forward).max() > 1e-4 * np.abs(forward).min(), "a fixed rtol of 1e-4 would fail"
    # one term in 3,000 lost is far above rounding; so is a relative error of 1e-4 in every sum
    for wrong in (split - terms[:, -1], split * np.float32(1 + 1e-4)):
        with pytest.raises(AssertionError, match="above the float32 rounding tolerance"):
            assert_order_close(wrong, forward, exact, "a real error")


def test_the_tolerance_grows_as_the_evidence_shrinks_and_is_never_zero():
    _, exact, forward, _, _ = sums()
    tol_all, n_all = order_tolerance(forward, exact)
    tol_one, n_one = order_tolerance(forward[:1], exact[:1])
    assert 30 < n_all <= 400 and n_one == pytest.approx(1.0)
    assert 1.4 < tol_all / np.linalg.norm(forward - exact) < 3, "many like errors: a factor near sqrt(2)"
    assert tol_one / abs(float(forward[0]) - exact[0]) > 1e5, "one error says little about another"
    # a reference that happens to be exact leaves float32's storage rounding of the result
    assert order_tolerance(exact, exact) == (pytest.approx(UNIT_ROUNDOFF_32 * np.linalg.norm(exact), rel=1e-12), 0.0)


#: The unit tests that compare float results of two computation orders, or of float32 against float64.
NUMERIC = ["tests/test_rounding.py", "tests/test_train.py", "tests/test_models.py", "tests/test_memory.py",
           "tests/test_threads.py", "tests/test_tasks.py", "tests/test_los.py", "tests/test_planner.py",
           "tests/test_plan_cells.py", "tests/test_evaluate.py", "tests/test_cuda.py"]
#: Left out of the rerun, to keep it near a minute: tests of the LOS controllers and the true-simulator
#: planner (numpy, no torch kernel), and training runs compared with themselves on one kernel path (the
#: loss falling, the resume after a kill), which the unit tests of a step cover there.
NOT_NUMERIC = "not los_ and not true_simulator and not lowers_the_loss and not resume_after_kill"


#: Other kernel paths of this CPU: torch's portable kernels (ATen's DEFAULT capability: no AVX2 or AVX-512
#: code of its own); and those with MKL's matrix products and oneDNN's convolutions held to SSE4 code too.
KERNEL_PATHS = {
    "aten-default": {"ATEN_CPU_CAPABILITY": "default"},
    "aten-default-mkl-onednn-sse4": {"ATEN_CPU_CAPABILITY": "default", "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
                                     "ONEDNN_MAX_CPU_ISA": "SSE41"},
}


@pytest.mark.pipeline
@pytest.mark.skipif(bool(os.environ.get(UNIT_ONLY)), reason="already a rerun on another kernel path")
@pytest.mark.parametrize("path", KERNEL_PATHS)
def test_the_numeric_unit_tests_pass_on_other_kernel_paths(path):
    """The numeric unit tests (``NUMERIC``) in a child pytest on another kernel path, with the device tests on
    the CPU (``FLOWMO_CHECK_DEVICE=cpu``); the tests that need a workflow run skip there (``UNIT_ONLY``). The
    child's own summary line is checked: something ran, nothing failed."""
    repo = Path(__file__).parent.parent
    env = dict(os.environ, **KERNEL_PATHS[path], FLOWMO_CHECK_DEVICE="cpu", **{UNIT_ONLY: "1"})
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-k", NOT_NUMERIC,
                           *NUMERIC], cwd=repo, env=env, capture_output=True, text=True)
    summary = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    assert proc.returncode == 0 and " passed" in summary and "failed" not in summary, \
        f"on kernel path {path} ({summary}):\n{proc.stdout[-4000:]}\n{proc.stderr[-2000:]}"
