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
