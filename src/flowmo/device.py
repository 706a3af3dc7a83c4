"""The torch device of a stage from its config setting (``train.device``, ``plan.device``)."""

from __future__ import annotations

from flowmo.errors import FlowmoError


class DeviceError(FlowmoError, RuntimeError):
    """A device setting that this machine cannot honour."""


def resolve_device(setting: str, key: str):
    """``auto``: CUDA where available, else the CPU; ``cpu``; ``cuda`` (refused without a CUDA device).

    ``key`` names the setting in the error message.
    """
    import torch

    if setting == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if setting == "cuda" and not torch.cuda.is_available():
        raise DeviceError(f"{key} is 'cuda' but no CUDA device is available")
    return torch.device(setting)


def describe_device(device) -> str:
    """What a run's device is, in words, for the paper's text: the GPU's name, or the CPU's model and the
    number of torch threads."""
    import platform

    import torch

    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    name = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            name = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), name)
    except OSError:
        pass
    threads = torch.get_num_threads()
    return f"{name} CPU, {threads} thread{'s' if threads != 1 else ''}"
