"""Device tests: what runs on a CUDA device agrees with the CPU (batches, a training step, evaluation).

They run where CUDA is available, and on the CPU when ``FLOWMO_CHECK_DEVICE=cpu`` (as
``flowmo device-check --cpu --tiny`` sets it, inside the suite): then the device-side batch
assembly (``WindowBatcher(gather_on_device=True)``) runs with torch on the CPU against the numpy path.
"""

import copy
import os

import numpy as np
import pytest
import torch
from conftest import Float64Batches, assert_order_close, one_step, profile

from flowmo.data import generate_dataset, load_dataset
from flowmo.evaluate import encode_all, rollout_all
from flowmo.models import MODELS, build, model_section
from flowmo.windows import WindowBatcher, draw_pool, pose_targets, window_index

DEVICE = os.environ.get("FLOWMO_CHECK_DEVICE") or ("cuda" if torch.cuda.is_available() else None)
pytestmark = pytest.mark.skipif(DEVICE is None, reason="no CUDA device (FLOWMO_CHECK_DEVICE=cpu runs these on CPU)")


@pytest.fixture(scope="module")
def cfg():
    return profile("test")


@pytest.fixture(scope="module")
def ds(cfg, tmp_path_factory):
    c = copy.deepcopy(cfg)
    c["data"]["train_episodes"] = 6
    return load_dataset(generate_dataset(c, "train", tmp_path_factory.mktemp("data") / "train", log=lambda m: None))


def windows_of(ds, cfg, n=12):
    w = window_index(ds.n_episodes, ds.steps, int(cfg["windows"]["horizon"]))
    return draw_pool(w, n, cfg["seed"], "device-test")


def batchers(ds, cfg):
    h, size = int(cfg["windows"]["horizon"]), int(cfg["render"]["size"])
    return WindowBatcher(ds, h, size, "cpu"), WindowBatcher(ds, h, size, DEVICE, gather_on_device=True)


@pytest.mark.parametrize("name", MODELS)
def test_batches_assembled_on_the_device_equal_the_hosts(name, cfg, ds):
    host, dev = batchers(ds, cfg)
    offsets = build(name, model_section(cfg, name)).offsets
    w = windows_of(ds, cfg)
    a, b = host.batch(w, offsets), dev.batch(w, offsets)
    assert b["frames"].device.type == torch.device(DEVICE).type
    assert torch.equal(a["frames"], b["frames"].cpu()), "the same frames, rendered once each"
    assert torch.equal(a["index"], b["index"].cpu())
    for key in ("hist_actions", "fut_actions"):
        assert torch.equal(a[key], b[key].cpu()), key
    ep, t = w[:, 0], w[:, 1]  # the targets from the states in float64: the exact reference of both
    exact = pose_targets(ds["states"][ep[:, None], t[:, None] + np.arange(host.horizon + 1)[None, :]])
    assert_order_close(b["target"], a["target"], exact, "the pose targets gathered on the device")


@pytest.mark.parametrize("name", ["flowmo", "rssm"])
def test_a_training_step_on_the_device_matches_the_cpus(name, cfg, ds):
    if name == "rssm" and torch.device(DEVICE).type == "cuda":
        pytest.skip("the RSSM's sampling noise comes from the device's generator: another draw than the CPU's")
    w = windows_of(ds, cfg, 8)
    host, dev = batchers(ds, cfg)
    cpu_scalars, cpu_grads, *_ = one_step(name, cfg, host, w, 0)
    dev_scalars, dev_grads, *_ = one_step(name, cfg, dev, w, 0)
    exact_scalars, exact_grads, *_ = one_step(name, cfg, host, w, 0, exact=True)
    assert_order_close(dev_grads, cpu_grads, exact_grads, f"{name}: the gradients on the device")
    assert_order_close(dev_scalars, cpu_scalars, exact_scalars, f"{name}: the loss and its terms on the device")


def test_evaluation_on_the_device_matches_the_cpus(cfg, ds):
    w = windows_of(ds, cfg, 16)
    host, dev = batchers(ds, cfg)
    torch.manual_seed(0)
    net = build("flowmo", model_section(cfg, "flowmo")).eval()
    preds = []
    for model, batcher in ((copy.deepcopy(net).to(dev.device), dev), (net, host),
                           (copy.deepcopy(net).double(), Float64Batches(host))):  # the last: the exact reference
        state, fut, target = encode_all(model, batcher, w, 5)
        preds.append(rollout_all(model, state, fut, 5))
    assert_order_close(preds[0], preds[1], preds[2], "the predicted poses on the device")
