"""The learned cells' candidate rollouts on ONNX Runtime (``plan.rollout: onnxruntime``, ``flowmo.plan.ort``): the
model's own rollout, traced, within float32 rounding of torch's, rerun byte for byte, and refused where it
cannot run."""

from __future__ import annotations

import copy
import sys

import numpy as np
import pytest
from conftest import assert_order_close

from flowmo.models import MODELS
from flowmo.names import BOATS


def _observed(model, cfg, data, rollout):
    """A predictor of ``rollout`` that has seen the same three episodes' last 12 frames and actions."""
    from flowmo.data import load_dataset
    from flowmo.plan.predictor import ModelPredictor
    from flowmo.render import hull_scale_for

    ds = load_dataset(data)
    eps, t = np.array([0, 1, 2]), 30
    boats = [BOATS[int(b)] for b in ds["boat"][eps]]
    pred = ModelPredictor(model, boats, cfg["render"]["size"], hull_scale=hull_scale_for(cfg["render"]),
                          rollout=rollout)
    pred.observe(ds["states"][eps, t - 12])
    for k in range(t - 11, t + 1):
        pred.observe(ds["states"][eps, k], ds["actions"][eps, k - 1])
    return pred


@pytest.mark.parametrize("name", MODELS)
def test_the_rollout_on_onnx_runtime_is_the_models_own_within_float32_rounding(name, tiny_models):
    """The traced rollout's poses are as close to the float64 rollout as torch's own float32 rollout is
    (PROTOCOL 20's rule), for every candidate of every episode, for the running episodes' rows alone too, and a
    second trace reruns byte for byte."""
    import torch

    from flowmo.checkpoints import load_model
    from flowmo.plan.predictor import _repeat

    cfg, data, root = tiny_models
    model, _ = load_model(root / f"{name}.pt", expect_model=name, cfg=cfg)
    by_torch = _observed(model, cfg, data, "torch")
    by_ort = _observed(model, cfg, data, "onnxruntime")
    cand = np.random.default_rng(7).uniform(-1, 1, size=(3, 16, 12, 3))
    ref = by_torch(cand)
    got = by_ort(cand)
    state = by_torch._state
    with torch.no_grad():  # the same state's rollout in float64: the exact reference
        wide = tuple(s.double() for s in state) if isinstance(state, tuple) else state.double()
        exact = copy.deepcopy(model).double().rollout(_repeat(wide, 16), torch.as_tensor(cand.reshape(48, 12, 3)))[0]
        exact = exact.numpy().reshape(ref.shape)
    assert_order_close(got, ref, exact, f"{name}: the traced rollout's poses")
    rows = np.array([0, 2])  # two of the three episodes, a batch the trace was not made at
    assert_order_close(by_ort(cand[rows], rows=rows), ref[rows], exact[rows], f"{name}: the running rows' poses")
    assert np.array_equal(_observed(model, cfg, data, "onnxruntime")(cand), got), f"{name}: a second trace"


def test_a_rollout_that_cannot_run_is_refused_by_name(monkeypatch):
    """An unknown backend, ONNX Runtime asked to plan on the GPU, a horizon other than the trace's, and a missing
    onnxruntime each stop with a message naming the setting."""
    import torch

    from flowmo.config import default_config
    from flowmo.models import build, model_section
    from flowmo.plan.ort import OrtRollout, RolloutError
    from flowmo.plan.predictor import ModelPredictor

    cfg = default_config()
    model = build("lewm", model_section(cfg, "lewm")).eval()
    with pytest.raises(RolloutError, match="unknown plan.rollout 'tensorrt'"):
        ModelPredictor(model, ["twin"], 32, rollout="tensorrt")
    with pytest.raises(RolloutError, match="plan.rollout: onnxruntime runs on the CPU"):
        ModelPredictor(model, ["twin"], 32, device="cuda", rollout="onnxruntime")
    state = torch.zeros(4, 128)
    traced = OrtRollout(model, state, torch.zeros(4, 5, 3), threads=1)
    assert traced(state[:3], torch.zeros(3, 5, 3)).shape == (3, 6, 4)
    with pytest.raises(RolloutError, match="horizon 5, not 7"):
        traced(state, torch.zeros(4, 7, 3))
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    with pytest.raises(RolloutError, match="needs the onnxruntime package.*plan.rollout: torch"):
        OrtRollout(model, state, torch.zeros(4, 5, 3), threads=1)
