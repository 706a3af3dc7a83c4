"""Memory (flowmo.memory): batches that halve on out of memory, a micro-batch that fits, clear messages."""

import copy

import numpy as np
import pytest
import torch
from conftest import assert_order_close

import flowmo.memory as mem
from flowmo.memory import OutOfMemory, auto_micro_batch, in_chunks, is_oom, training_frame_bytes


def flaky(limit):
    """A computation over items that runs out of memory on slices of more than ``limit`` items."""
    sizes = []

    def fn(sl):
        sizes.append(sl.stop - sl.start)
        if sl.stop - sl.start > limit:
            raise torch.OutOfMemoryError("CUDA out of memory. Tried to allocate 9.00 GiB")
        return np.arange(sl.start, sl.stop) ** 2

    return fn, sizes


def test_chunks_halve_on_out_of_memory_and_give_the_same_results():
    fn, sizes = flaky(3)
    parts, fitted = in_chunks(fn, 20, 16, "evaluation", "eval.batch")
    np.testing.assert_array_equal(np.concatenate(parts), np.arange(20) ** 2)
    assert fitted == 2 and sizes[:4] == [16, 8, 4, 2], "16 -> 8 -> 4 -> 2, then on from the failed slice"
    assert set(sizes[4:]) == {2}


def test_a_single_item_out_of_memory_names_the_stage_and_the_setting():
    fn, _ = flaky(0)
    with pytest.raises(OutOfMemory, match=r"planning \(candidate rollouts\): out of memory with a single item; "
                                          r"lower plan.planner.candidates"):
        in_chunks(fn, 5, 4, "planning (candidate rollouts)", "plan.planner.candidates")


def test_only_out_of_memory_errors_are_retried():
    def broken(sl):
        raise RuntimeError("mat1 and mat2 shapes cannot be multiplied")

    with pytest.raises(RuntimeError, match="shapes cannot be multiplied"):
        in_chunks(broken, 5, 4, "evaluation", "eval.batch")
    assert is_oom(RuntimeError("DefaultCPUAllocator: can't allocate memory: you tried to allocate 1 bytes"))
    assert not is_oom(ValueError("out of memory"))


def test_auto_micro_batch_is_the_largest_halving_that_fits(monkeypatch):
    per_frame = training_frame_bytes(160)
    monkeypatch.setattr(mem, "available_bytes", lambda device: int(100 * 32 * per_frame / mem.HEADROOM))
    assert auto_micro_batch(256, 32, 160, (32, 64, 64, 128), "cpu") == 64, "64 x 32 frames fit, 128 do not"
    assert auto_micro_batch(256, 1, 160, (32, 64, 64, 128), "cpu") == 256, "all fits"
    monkeypatch.setattr(mem, "available_bytes", lambda device: 0)
    assert auto_micro_batch(256, 32, 160, (32, 64, 64, 128), "cpu") == 1, "one window at least"


def test_the_frame_estimate_grows_with_the_pixels_and_matches_the_paper_steps_measured():
    assert training_frame_bytes(64) > 3.5 * training_frame_bytes(32)
    # PROTOCOL 19, measured at batch 256 and 160 px: the process peaked at 10.7 GiB for FlowMo-WM in
    # micro-batches of 128 windows (3,580 distinct frames a step), 12.4 GiB for PlaNet/RSSM in micro-batches
    # of 64 (8,165), 11.8 GiB for TD-MPC2 unsplit (2,048)
    for frames, gib in ((3580 / 2, 10.7), (8165 / 4, 12.4), (2048, 11.8)):
        assert 0.9 < frames * training_frame_bytes(160) / (gib * 2 ** 30) < 1.1


def test_the_planners_rollouts_split_after_out_of_memory_and_give_the_same_poses():
    from flowmo.config import default_config
    from flowmo.models import build, model_section
    from flowmo.plan.predictor import ModelPredictor

    cfg = default_config()
    torch.manual_seed(0)
    net = build("flowmo", model_section(cfg, "flowmo")).eval()
    state = np.zeros((3, 9))
    state[:, :3] = [[2.0, 3.0, 0.1], [5.0, 5.0, -1.0], [7.0, 2.0, 2.5]]
    cand = np.random.default_rng(0).uniform(-1, 1, (3, 6, 10, 3))
    boats = ["twin", "triangle", "twin"]
    whole = ModelPredictor(net, boats, 32)
    whole.observe(state)
    expected = whole(cand)
    exact = ModelPredictor(copy.deepcopy(net).double(), boats, 32)  # the same rollouts in float64
    exact.observe(state)
    exact = exact(cand)

    rollout = net.rollout
    sizes = []

    def tight(state, fut, **kw):
        sizes.append(len(fut))
        if len(fut) > 5:
            raise torch.OutOfMemoryError("CUDA out of memory")
        return rollout(state, fut, **kw)

    net.rollout = tight
    split = ModelPredictor(net, boats, 32)
    split.observe(state)
    assert_order_close(split(cand), expected, exact, "the split rollouts' poses")
    assert split.chunk == 4 and sizes[:3] == [18, 9, 4], "18 -> 9 -> 4 rows, kept for the next decision"
    split(cand)
    assert sizes[-1] <= 4


def test_an_out_of_memory_error_no_stage_caught_ends_with_a_message_not_a_traceback(monkeypatch, capsys):
    import flowmo.cli as cli

    def oom(stage, args):
        raise torch.OutOfMemoryError("CUDA out of memory. Tried to allocate 2.00 GiB")

    monkeypatch.setattr(cli, "run", oom)
    assert cli.main(["generate-dataset", "--split", "test", "--out", "dataset=unused"]) == 3
    err = capsys.readouterr().err
    assert err.startswith("flowmo generate-dataset: error: out of memory (CUDA out of memory.") and "eval.batch" in err

    def bug(stage, args):
        raise RuntimeError("index 3 is out of bounds")

    monkeypatch.setattr(cli, "run", bug)
    with pytest.raises(RuntimeError, match="out of bounds"):
        cli.main(["generate-dataset", "--split", "test", "--out", "dataset=unused"])
