"""Outputs at 1 and at 2 torch threads, on one machine.

Byte-identical at any thread count, because their order of computation does not depend on it: the datasets
(the simulator's torch use is elementwise), the rendered frames (integer writes) and the LOS cells (numpy,
one thread of sums). Training is not: torch's CPU kernels split the reductions of a convolution's and a
matrix product's gradients by thread count, so the float32 sums round in another order. So a training step
at 2 threads must equal the step at 1 by the rounding rule of ``assert_order_close`` (against the step in
float64), and the weights of a short run (the quick profile's 6 steps, tests/quick.yaml) must be within
Adam's bound on how far two runs can part: ``adam_step_bound``. Its losses are not compared: after the
first step the two runs' weights differ, and no rounding rule bounds the loss of other weights.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import QUICK_OVERLAY, assert_order_close, profile

from flowmo.train import lr_at

SCRIPT = """
import sys, numpy as np, torch
torch.set_num_threads(int(sys.argv[1]))
out = sys.argv[2]
sys.path.insert(0, sys.argv[4])
from conftest import one_step, step_windows
from flowmo.config import REPO_ROOT, load
from flowmo.data import generate_dataset, load_dataset
from flowmo.plan.cell import write_cell
from flowmo.render import render
from flowmo.stages import job_config
from flowmo.train import train
cfg = load([REPO_ROOT / "config/config.yaml", REPO_ROOT / "config/test.yaml", sys.argv[3]])
data = generate_dataset(cfg, "train", out + "/data", log=lambda m: None)
states = load_dataset(data)["states"]
np.save(out + "/frames.npy", render(states[:, ::7, :3].reshape(-1, 3), "twin", 24))
los = job_config(cfg, "plan_cell_los", method="estimator_los", boat="twin", task="reach", flow="vortex")
write_cell(los, "estimator_los", "twin", "reach", "vortex", out + "/cell.csv", out + "/cell.npz", log=lambda m: None)
train("lewm", cfg, data, out + "/lewm.pt", out + "/lewm.csv", out + "/ckpt", log=lambda m: None)
from flowmo.windows import WindowBatcher
ds = load_dataset(data)
batcher = WindowBatcher(ds, cfg["windows"]["horizon"], cfg["render"]["size"])
windows = step_windows(ds, cfg["windows"]["horizon"])
step = {}
for exact in (False, True) if sys.argv[1] == "1" else (False,):
    scalars, grads, _, _, _ = one_step("lewm", cfg, batcher, windows, 0, exact=exact)
    step["exact" if exact else "float32"] = {"scalars": torch.tensor(scalars, dtype=torch.float64), **grads}
torch.save(step, out + "/step.pt")
"""


def adam_step_bound(lrs, beta1: float, beta2: float) -> float:
    """The most Adam (and AdamW, whose decay only shrinks the gap between two runs' weights) can move one
    weight over steps at learning rates ``lrs``, whatever its gradients. At step t the update is
    lr_t m_t / sqrt(v_t) times the bias corrections sqrt(1 - beta2^t) / (1 - beta1^t), with
    m_t = (1 - beta1) sum_k beta1^(t-k) g_k and v_t = (1 - beta2) sum_k beta2^(t-k) g_k^2; by Cauchy-Schwarz
    |m_t| / sqrt(v_t) <= (1 - beta1) / sqrt(1 - beta2) * sqrt(sum_{j<t} (beta1^2 / beta2)^j), which is 1 at
    t = 1 once corrected (Kingma and Ba 2015, sec. 2.1, give the limit of large t). Two runs from the same
    weights part by at most twice the sum."""
    total = 0.0
    for t, lr in enumerate(lrs, start=1):
        grow = sum((beta1 ** 2 / beta2) ** j for j in range(t))
        total += lr * (1 - beta1) / (1 - beta2) ** 0.5 * grow ** 0.5 * (1 - beta2 ** t) ** 0.5 / (1 - beta1 ** t)
    return 2 * total


@pytest.mark.pipeline
def test_outputs_at_one_and_two_threads(tmp_path):
    runs = {}
    for threads in (1, 2):  # one after the other: never two 2-thread torch processes side by side
        out = tmp_path / str(threads)
        out.mkdir()
        proc = subprocess.run([sys.executable, "-c", SCRIPT, str(threads), str(out), str(QUICK_OVERLAY),
                               str(Path(__file__).parent)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs[threads] = out
    one, two = runs[1], runs[2]
    for name in sorted(p.name for p in (one / "data").iterdir()):
        assert (one / "data" / name).read_bytes() == (two / "data" / name).read_bytes(), f"dataset file {name}"
    assert np.array_equal(np.load(one / "frames.npy"), np.load(two / "frames.npy")), "rendered frames"
    for name in ("cell.csv", "cell.npz"):
        assert (one / name).read_bytes() == (two / name).read_bytes(), f"LOS cell {name}"
    # one training step: at 2 threads as at 1, up to the order of float32 sums
    s1, s2 = (torch.load(run / "step.pt", weights_only=True) for run in (one, two))
    grads = lambda s: {k: v for k, v in s.items() if k != "scalars"}
    assert_order_close(grads(s2["float32"]), grads(s1["float32"]), grads(s1["exact"]), "gradients at 2 threads")
    assert_order_close(s2["float32"]["scalars"], s1["float32"]["scalars"], s1["exact"]["scalars"],
                       "the loss and its terms at 2 threads")
    # a short run: two runs part by no more than Adam lets any weight move
    a, b = (torch.load(run / "lewm.pt", weights_only=True)["model_state"] for run in (one, two))
    assert a.keys() == b.keys()
    tc = profile("quick")["train"]
    bound = adam_step_bound([lr_at(t, tc) for t in range(int(tc["steps"]))], 0.9, 0.999)  # AdamW's betas
    diff = torch.cat([(a[k] - b[k]).abs().flatten() for k in a if a[k].is_floating_point()])
    assert float(diff.max()) <= bound, f"weights differ by up to {float(diff.max()):.2e} (Adam's bound {bound:.1e})"
