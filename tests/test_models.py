"""The four world models (flowmo.models) and windows (flowmo.windows)."""

import numpy as np
import pytest
import torch
from conftest import assert_order_close, profile

from flowmo.data import Dataset, build_episodes
from flowmo.models import MODELS, PAPER_PARAMS, build, n_params
from flowmo.models.flowmo import LONG, SHORT
from flowmo.models.layers import Encoder, SimNorm, mlp
from flowmo.render import hull_scale_for
from flowmo.train import model_section
from flowmo.windows import HISTORY, WindowBatcher, draw_pool, pose_targets, valid_times, window_index


@pytest.fixture(scope="module")
def cfg():
    return profile("test")


@pytest.fixture(scope="module")
def dataset(cfg):
    cols, _ = build_episodes(cfg, "train")
    return Dataset(None, {"n_episodes": cfg["data"]["train_episodes"], "steps": cfg["data"]["steps"]}, cols)


@pytest.fixture(scope="module")
def batcher(cfg, dataset):
    return WindowBatcher.for_config(dataset, cfg)


def some_windows(cfg, n=6):
    w = window_index(cfg["data"]["train_episodes"], cfg["data"]["steps"], cfg["windows"]["horizon"])
    return w[np.random.default_rng(0).choice(len(w), n, replace=False)]


def test_window_counts_match_the_paper():
    assert len(valid_times(300, 60)) == 209
    assert len(window_index(2400, 300, 60)) == 501_600
    w = window_index(3, 100, 20)
    assert w[:, 1].min() == HISTORY and w[:, 1].max() == 100 - 20
    pool = draw_pool(window_index(50, 300, 60), 4000, 1, "train")
    assert len(np.unique(pool[:, 0] * 1000 + pool[:, 1])) == 4000, "drawn without replacement"
    with pytest.raises(ValueError, match="only"):
        draw_pool(w, 10_000, 1, "train")


def test_window_index_convention(cfg, dataset, batcher):
    H = cfg["windows"]["horizon"]
    w = some_windows(cfg, 4)
    b = batcher.batch(w, (0,))
    for i, (ep, t) in enumerate(w):
        np.testing.assert_allclose(b["hist_actions"][i].numpy(), dataset["actions"][ep, t - HISTORY:t], atol=1e-7)
        np.testing.assert_allclose(b["fut_actions"][i].numpy(), dataset["actions"][ep, t:t + H], atol=1e-7)
        np.testing.assert_allclose(b["target"][i].numpy(), pose_targets(dataset["states"][ep, t:t + H + 1]),
                                   atol=1e-6)


def test_batch_renders_each_distinct_frame_once(cfg, dataset, batcher):
    from flowmo.render import render
    from flowmo.sim import BOATS

    m = build("flowmo", model_section(cfg, "flowmo"))
    w = some_windows(cfg, 5)
    w[1] = w[0] + [0, 1]  # overlapping windows share frames
    b = batcher.batch(w, m.offsets)
    keys = {(e, t + o) for e, t in w for o in m.offsets}
    assert b["frames"].shape[0] == len(keys)
    for i, (ep, t) in enumerate(w):
        for k, o in enumerate(m.offsets):
            frame = b["frames"][b["index"][i, k]].numpy()
            boat = BOATS[int(dataset["boat"][ep])]
            expect = render(dataset["states"][ep, t + o, :3][None], boat, cfg["render"]["size"],
                            hull_scale_for(cfg["render"]))
            assert np.array_equal(frame, expect[0])


@pytest.mark.parametrize("name", MODELS)
def test_shapes_and_parameter_counts(name, cfg, batcher):
    model = build(name, model_section(cfg, name)).eval()
    n = n_params(model)
    assert abs(n / PAPER_PARAMS[name] - 1) < 0.01, f"{name}: {n} parameters vs the paper's {PAPER_PARAMS[name]}"
    b = batcher.batch(some_windows(cfg), model.offsets)
    with torch.no_grad():
        pred, aux = model(b["frames"], b["index"], b["hist_actions"], b["fut_actions"])
    assert pred.shape == b["target"].shape == (6, cfg["windows"]["horizon"] + 1, 4)
    assert torch.isfinite(pred).all()
    if name != "flowmo":
        with pytest.raises(ValueError, match="no context"):
            model(b["frames"], b["index"], b["hist_actions"], b["fut_actions"], context="zero")


def test_flowmo_branches_and_dimensions(cfg, batcher):
    m = build("flowmo", model_section(cfg, "flowmo")).eval()
    assert SHORT == tuple(range(-7, 1)) and LONG == (-28, -24, -20, -16, -12, -8, -4, 0)
    assert len(m.offsets) == 14, "short and long branches share frames t-4 and t"
    b = batcher.batch(some_windows(cfg), m.offsets)
    with torch.no_grad():
        z, c = m.encode(b["frames"], b["index"], b["hist_actions"])
    assert z.shape == (6, 112) and c.shape == (6, 8)


def test_zero_context_is_exactly_the_base_transition(cfg, batcher):
    torch.manual_seed(0)
    m = build("flowmo", model_section(cfg, "flowmo")).eval()
    b = batcher.batch(some_windows(cfg), m.offsets)
    with torch.no_grad():
        z, c = m.encode(b["frames"], b["index"], b["hist_actions"])
        a = b["fut_actions"][:, 0]
        zero = torch.zeros_like(c)
        assert torch.equal(m.transition(z, a, zero), z + m.base(z, a))
        assert not torch.equal(m.transition(z, a, c), z + m.base(z, a))
        pred_zero, _ = m.rollout((z, c), b["fut_actions"], context="zero")
        zz, manual = z, [z]
        for h in range(b["fut_actions"].shape[1]):
            zz = zz + m.base(zz, b["fut_actions"][:, h])
            manual.append(zz)
        assert torch.equal(pred_zero, m.head(torch.stack(manual, 1)))
        inferred, _ = m.rollout((z, c), b["fut_actions"])
        perm = torch.tensor([1, 2, 3, 4, 5, 0])
        shuffled, _ = m.rollout((z, c), b["fut_actions"], context="shuffled", perm=perm)
        assert not torch.allclose(shuffled, inferred)
        # shuffling permutes the context only: window i rolls out with window perm[i]'s context
        manual_i, _ = m.rollout((z[:1], c[perm[:1]]), b["fut_actions"][:1])
        assert torch.allclose(shuffled[:1], manual_i, atol=1e-6)
        with pytest.raises(ValueError, match="context"):
            m.rollout((z, c), b["fut_actions"], context="random")


def test_rssm_samples_in_training_and_is_deterministic_in_eval(cfg, batcher):
    m = build("rssm", model_section(cfg, "rssm"))
    b = batcher.batch(some_windows(cfg), m.offsets)
    args = (b["frames"], b["index"], b["hist_actions"], b["fut_actions"])
    m.eval()
    with torch.no_grad():
        a, aux = m(*args)
        assert torch.equal(a, m(*args)[0])
    m.train()
    with torch.no_grad():
        assert not torch.equal(m(*args)[0], m(*args)[0])


def test_rssm_kl_is_the_closed_form_of_two_diagonal_gaussians():
    from flowmo.models.rssm import gaussian_kl

    g = torch.Generator().manual_seed(3)
    qm, pm = torch.randn(5, 7, generator=g), torch.randn(5, 7, generator=g)
    qs, ps = torch.rand(5, 7, generator=g) + 0.1, torch.rand(5, 7, generator=g) + 0.1
    ref = torch.distributions.kl_divergence(torch.distributions.Normal(qm, qs), torch.distributions.Normal(pm, ps))
    torch.testing.assert_close(gaussian_kl(qm, qs, pm, ps), ref.sum(-1))
    # one dimension by hand: KL(N(0, 1) || N(1, 2^2)) = log 2 + (1 + 1) / 8 - 1/2
    one = gaussian_kl(torch.zeros(1, 1), torch.ones(1, 1), torch.ones(1, 1), torch.full((1, 1), 2.0))
    assert one.item() == pytest.approx(np.log(2) + 2 / 8 - 0.5)
    assert gaussian_kl(qm, qs, qm, qs).abs().max() < 1e-6, "zero for equal distributions"


def test_free_nats_clamp_binds_below_and_only_below():
    from flowmo.models.rssm import free_bits

    kl = torch.tensor([[0.2, 3.0], [0.5, 1.5]], requires_grad=True)
    loss = free_bits(kl, 1.0)
    assert loss.item() == pytest.approx((1.0 + 3.0 + 1.0 + 1.5) / 4), "steps below 1 nat count as 1 nat"
    assert loss.item() > kl.mean().item(), "the clamp binds here"
    loss.backward()
    assert torch.equal(kl.grad, torch.tensor([[0.0, 0.25], [0.0, 0.25]])), "no gradient where it binds"
    assert free_bits(torch.tensor([2.0, 4.0]), 1.0).item() == pytest.approx(3.0), "above it, the plain mean"


def test_tdmpc2_layers_are_td_mpc2s_layer_normalized_logits_into_simnorm(cfg):
    """TD-MPC2's MLPs: Linear -> LayerNorm -> Mish in every hidden layer, and the encoder and the dynamics end
    in Linear -> LayerNorm -> SimNorm, so each softmax sees logits of zero mean and unit variance whatever
    the scale of its input (without the LayerNorm, a large input saturates every group to one-hot)."""
    net = build("tdmpc2", model_section(cfg, "tdmpc2"))
    for part, n_in in ((net.fuse, net.fuse[0].in_features), (net.dynamics, net.dynamics[0].in_features)):
        kinds = [type(m).__name__ for m in part]
        assert kinds[-3:] == ["Linear", "LayerNorm", "SimNorm"] and kinds[1:3] == ["LayerNorm", "Mish"], kinds
        x = 1e4 * torch.randn(5, n_in, generator=torch.Generator().manual_seed(0))
        logits = part[:-1](x)
        torch.testing.assert_close(logits.mean(-1), torch.zeros(5), atol=1e-4, rtol=0)
        torch.testing.assert_close(logits.std(-1, unbiased=False), torch.ones(5), atol=1e-3, rtol=0)
        z = part(x).view(5, -1, 8)
        torch.testing.assert_close(z.sum(-1), torch.ones(z.shape[:2]))
        assert z.max() < 0.99, "no group saturated to one-hot"
    plain = mlp([4, 6, 3], act=torch.nn.Mish, norm=True)
    assert [type(m).__name__ for m in plain] == ["Linear", "LayerNorm", "Mish", "Linear"], "no output act: a Linear"


def test_simnorm_and_encoder_coordinates():
    z = torch.randn(3, 16)
    s = SimNorm(8)(z)
    assert torch.allclose(s.view(3, 2, 8).sum(-1), torch.ones(3, 2))
    with pytest.raises(ValueError):
        SimNorm(8)(torch.randn(3, 12))
    enc = Encoder()
    c = enc.coords(4, "cpu", torch.float32)[0]
    assert torch.allclose(c[0, 0], torch.tensor([0.125, 0.375, 0.625, 0.875]))  # x grows with the column
    assert torch.allclose(c[1, :, 0], torch.tensor([0.875, 0.625, 0.375, 0.125]))  # y falls with the row
    with pytest.raises(ValueError, match="uint8"):
        enc(torch.zeros(2, 32, 32, 3))


def _flowmo_as_written(m, state, fut_actions):
    """FlowMo-WM's rollout as the paper writes it: ``transition`` and the pose head at every step."""
    z, c = state
    poses = [m.head(z)]
    for h in range(fut_actions.shape[1]):
        z = m.transition(z, fut_actions[:, h], c)
        poses.append(m.head(z))
    return torch.stack(poses, dim=1)


def _rssm_filtering_as_written(m, emb, hist_actions):
    """PlaNet/RSSM's filtering step by step: GRU cell, prior and posterior nets, the KL at every step."""
    from flowmo.models.rssm import _gaussian, gaussian_kl

    h = emb.new_zeros(emb.shape[0], m.deter)
    s = emb.new_zeros(emb.shape[0], m.stoch)
    kls = []
    for k in range(emb.shape[1]):
        h = m.cell(torch.cat([s, hist_actions[:, k]], dim=-1), h)
        pm, ps = _gaussian(m.prior_net(h))
        qm, qs = _gaussian(m.post_net(torch.cat([h, emb[:, k]], dim=-1)))
        kls.append(gaussian_kl(qm, qs, pm, ps))
        s = m._sample(qm, qs, k)
    return h, s, torch.stack(kls, dim=1)


def _outputs_and_grads(m, fn_, inputs):
    m.zero_grad(set_to_none=True)
    out = fn_(*inputs)
    out = torch.cat([o.flatten() for o in out]) if isinstance(out, tuple) else out.flatten()
    (out * torch.linspace(-1, 1, out.numel(), dtype=out.dtype)).sum().backward()
    grads = [p.grad.flatten() for p in m.parameters() if p.grad is not None]
    return torch.cat([out.detach(), *grads]).numpy()


@pytest.mark.parametrize("name", ["flowmo", "rssm"])
def test_the_fused_computations_equal_the_paper_form_to_rounding(cfg, batcher, name):
    """FlowMo-WM's rollout (the two drift calls sharing their products, the pose head once over the stacked
    latents) equals the transition z + F + R(c) - R(0) with the head at every step; PlaNet/RSSM's filtering
    (prior and KL after the loop) equals the per-step form: outputs and parameter gradients, within the
    rounding rule against the same computation in float64, with the RSSM's noise fixed."""
    torch.manual_seed(0)
    m = build(name, model_section(cfg, name)).train()
    b = batcher.batch(some_windows(cfg), m.offsets)
    emb = m.encoder(b["frames"]).detach()[b["index"]]
    if name == "flowmo":
        state = tuple(x.detach() for x in m.encode_embeddings(emb, b["hist_actions"]))
        fused = lambda mm, st, fut: mm.rollout(st, fut)[0]
        inputs = lambda dt: (tuple(x.to(dt) for x in state), b["fut_actions"].to(dt))
        written = _flowmo_as_written
    else:
        m._noise = torch.randn(len(b["index"]), emb.shape[1], m.stoch)
        fused = lambda mm, e, a: mm.encode_embeddings(e, a)
        inputs = lambda dt: (emb.to(dt), b["hist_actions"].to(dt))
        written = _rssm_filtering_as_written
    variant = _outputs_and_grads(m, lambda *x: fused(m, *x), inputs(torch.float32))
    reference = _outputs_and_grads(m, lambda *x: written(m, *x), inputs(torch.float32))
    m.double()
    if name == "rssm":
        m._noise = m._noise.double()
    exact = _outputs_and_grads(m, lambda *x: written(m, *x), inputs(torch.float64))
    assert_order_close(variant, reference, exact, f"{name}: fused against the paper form")
