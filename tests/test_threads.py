"""Outputs at 1 and at 2 torch threads.

Byte-identical at any thread count: the datasets (the simulator's torch use is elementwise), the rendered
frames and the LOS cells. Training is not bitwise: torch's CPU kernels split the reductions of a
convolution's and a matrix product's gradients by thread count, so the float sums round differently; the
losses agree to 1e-4 relative and the weights within AdamW's step bound, which this test pins over the
quick profile's 6 steps (tests/quick.yaml), at a hundredth of the test profile's 500 steps of batch 8 (over
which the rounding differences compound, so its losses need not agree to 1e-4; not measured).
"""

import subprocess
import sys

import numpy as np
import torch
from conftest import QUICK_OVERLAY, TEST_PROFILE

from flowmo.config import REPO_ROOT, load

SCRIPT = """
import sys, numpy as np, torch
torch.set_num_threads(int(sys.argv[1]))
out = sys.argv[2]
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
"""


def test_outputs_at_one_and_two_threads(tmp_path):
    runs = {}
    for threads in (1, 2):  # one after the other: never two 2-thread torch processes side by side
        out = tmp_path / str(threads)
        out.mkdir()
        proc = subprocess.run([sys.executable, "-c", SCRIPT, str(threads), str(out), str(QUICK_OVERLAY)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs[threads] = out
    one, two = runs[1], runs[2]
    for name in sorted(p.name for p in (one / "data").iterdir()):
        assert (one / "data" / name).read_bytes() == (two / "data" / name).read_bytes(), f"dataset file {name}"
    assert np.array_equal(np.load(one / "frames.npy"), np.load(two / "frames.npy")), "rendered frames"
    for name in ("cell.csv", "cell.npz"):
        assert (one / name).read_bytes() == (two / name).read_bytes(), f"LOS cell {name}"
    a, b = (torch.load(run / "lewm.pt", weights_only=True)["model_state"] for run in (one, two))
    assert a.keys() == b.keys()
    # Adam moves a weight by up to lr (1 - beta1) / sqrt(1 - beta2) per step whatever its gradient's size
    # (Kingma and Ba 2015, sec. 2.1), so a weight whose gradient is near zero can step differently at another
    # thread count: no weight may differ by more than that over the run, and nearly all agree far more closely
    cfg = load([REPO_ROOT / "config/config.yaml", TEST_PROFILE, QUICK_OVERLAY])
    bound = cfg["train"]["steps"] * cfg["train"]["lr"] * 0.1 / 0.001 ** 0.5
    diff = torch.cat([(a[k] - b[k]).abs().flatten() for k in a])
    assert 0 < float(diff.max()) <= bound, f"weights differ by up to {float(diff.max()):.2e} (bound {bound:.1e})"
    assert float((diff > 1e-4).float().mean()) < 0.05, "all but a few weights agree to 1e-4"
    la, lb = (np.loadtxt(run / "lewm.csv", delimiter=",", skiprows=1)[:, 1:6] for run in (one, two))
    np.testing.assert_allclose(la, lb, rtol=1e-4, err_msg="training losses")
