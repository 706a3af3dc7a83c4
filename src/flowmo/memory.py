"""Memory: what a stage may hold, how large its batches may be, and what to say when they do not fit.

Three things, used by training, evaluation, probes and planning alike:

* ``available_bytes(device)``: the memory a stage may still take (``MemAvailable`` of /proc/meminfo on the
  CPU, the free memory of the CUDA device);
* ``training_frame_bytes(size, channels)``: what one distinct frame costs in a training step, forward and
  backward (the encoder's activations kept for the backward pass dominate a step; measured against the
  paper profile's steps in ``studies/paper_scale/paper_scale.py``, PROTOCOL section 19);
* ``in_chunks(fn, n, chunk, stage, setting)``: ``fn`` over consecutive slices of ``chunk`` items, halving
  the slices after an out-of-memory error and going on from the slice that failed; at one item it stops
  with an ``OutOfMemory`` error that names the stage and the setting to lower, never a bare traceback.
  Inference only: each item is computed on its own, so on the CPU a smaller slice gives the same numbers
  (on CUDA, kernels chosen by batch size may differ in the last bits).
"""

from __future__ import annotations

from flowmo.errors import FlowmoError

# Of the memory available when a stage starts, the share its estimated peak may take.
HEADROOM = 0.6
# Floats kept per element of the encoder's convolution outputs in a training step (the convolution's,
# the GroupNorm's and the SiLU's outputs, for the backward pass), and per input pixel (the uint8 frame as
# float, the CoordConv input and its gradient-free copies). Checked against measured steps: section 19.
FLOATS_PER_CONV_ELEMENT = 3.0
FLOATS_PER_PIXEL = 8.0
# The process's measured peak per distinct frame over the count above (PROTOCOL 19: FlowMo-WM, PlaNet/RSSM
# and TD-MPC2 steps at 160 px, within 5 % of the estimate with this factor).
CALIBRATION = 1.25


class OutOfMemory(FlowmoError, MemoryError):
    """A stage ran out of memory even at its smallest batch; the message names the setting to lower."""


def is_oom(exc: BaseException) -> bool:
    """Whether ``exc`` is torch's out-of-memory error (CUDA) or the CPU allocator's refusal."""
    import torch

    if isinstance(exc, torch.OutOfMemoryError):
        return True
    return isinstance(exc, RuntimeError) and ("can't allocate memory" in str(exc) or "out of memory" in str(exc))


def available_bytes(device) -> int:
    """The memory a stage may still take on ``device``."""
    import torch

    device = torch.device(device)
    if device.type == "cuda":
        free, _ = torch.cuda.mem_get_info(device)
        return int(free)
    try:
        with open("/proc/meminfo") as f:
            info = {line.split(":")[0]: int(line.split()[1]) * 1024 for line in f if ":" in line}
        return info.get("MemAvailable", info["MemFree"])
    except (OSError, KeyError, ValueError):
        import os

        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")


def peak_rss_bytes() -> int:
    """This process's peak resident memory so far."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def training_frame_bytes(size: int, channels=(32, 64, 64, 128)) -> int:
    """Estimated memory of one distinct frame in a training step at ``size`` px (stride-2 convolutions)."""
    conv, side = 0, int(size)
    for c in channels:
        side = (side + 1) // 2
        conv += int(c) * side * side
    return int(4 * CALIBRATION * (FLOATS_PER_CONV_ELEMENT * conv + FLOATS_PER_PIXEL * size * size))


def auto_micro_batch(batch: int, frames_per_window: int, size: int, channels, device) -> int:
    """``train.micro_batch: auto``: the largest of batch, batch/2, batch/4, ... windows whose estimated step
    (``frames_per_window`` distinct frames per window at most) fits ``HEADROOM`` of the memory available on
    ``device``. One window at least: on CUDA, an error at run time still halves."""
    budget = HEADROOM * available_bytes(device)
    per_window = frames_per_window * training_frame_bytes(size, channels)
    micro = int(batch)
    while micro > 1 and micro * per_window > budget:
        micro = (micro + 1) // 2
    return micro


def in_chunks(fn, n: int, chunk: int, stage: str, setting: str) -> tuple[list, int]:
    """``[fn(slice) ...]`` over ``n`` items in slices of ``chunk``, and the slice size that fitted: it halves
    on out of memory (a caller may start its next call from that size).

    ``fn`` must compute each item independently of the others in its slice (inference), so the results do
    not depend on the slicing. ``stage`` and ``setting`` name what ran and what to lower in the error.
    """
    import torch

    out, lo, size = [], 0, max(1, int(chunk))
    while lo < n:
        sl = slice(lo, min(lo + size, n))
        try:
            out.append(fn(sl))
        except RuntimeError as e:  # torch.OutOfMemoryError is one
            if not is_oom(e):
                raise
            if torch.cuda.is_available():
                torch.cuda.empty_cache()
            if size == 1:
                raise OutOfMemory(f"{stage}: out of memory with a single item; lower {setting} or free memory "
                                  f"on the device") from None
            size = max(1, size // 2)
            continue
        lo = sl.stop
    return out, size
