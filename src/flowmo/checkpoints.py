"""Model files and resume checkpoints: what a trained model records of how it was made, written atomically and
read back with ``weights_only=True``, refusing a file that is corrupt, foreign or made under another config.

Evaluation, planning and the paper's numbers load models from here without importing the training loop.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

import torch

from flowmo.errors import FlowmoError
from flowmo.io import atomic_write_bytes
from flowmo.models import build, model_section
from flowmo.names import HISTORY
from flowmo.render import hull_scale_for

MODEL_FORMAT = "flowmo-model"
CKPT_FORMAT = "flowmo-checkpoint"
VERSION = 3  # 2: model files record their image size, history and horizon; 3: and the hull's drawn scale


class CheckpointError(FlowmoError, RuntimeError):
    """A checkpoint or model file that is corrupt or does not match what was asked for."""


def fingerprint(name: str, cfg: dict, data_manifest: dict, train_seed: int = 0) -> str:
    """Identity of a training run: model, its architecture, windows, training settings, seeds and data."""
    ident = {
        "model": name,
        "arch": model_section(cfg, name),
        "windows": cfg["windows"],
        "train": {k: v for k, v in cfg["train"].items() if k not in ("device", "log_every", "micro_batch", "seeds",
                                                                  "from")},
        "seed": cfg["seed"],
        "render": cfg["render"],
        "data": {k: v["sha256"] for k, v in sorted(data_manifest["columns"].items())},
        **({"train_seed": int(train_seed)} if train_seed else {}),
    }
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()


def save(obj, path: Path) -> None:
    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path, fmt: str) -> dict:
    """torch.load with weights_only=True, refusing corrupt or foreign files with a clear message."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: missing")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises several types for a damaged zip or pickle
        raise CheckpointError(f"{path}: unreadable or corrupt checkpoint ({type(e).__name__}: {e})") from None
    if not isinstance(obj, dict) or obj.get("format") != fmt or obj.get("version") != VERSION:
        raise CheckpointError(f"{path}: not a {fmt} file of version {VERSION}")
    return obj


def frames_of(cfg: dict) -> dict:
    """What a model's frames were drawn with: the image size and the hull's drawn scale."""
    return {"image_size": int(cfg["render"]["size"]), "hull_scale": hull_scale_for(cfg["render"])}


def made_with(cfg: dict, name: str) -> dict:
    """What a model file records of how its model was made: the image size and the hull's drawn scale in its
    frames, the history and horizon of its windows and its architecture."""
    arch = model_section(cfg, name)
    return {**frames_of(cfg), "history": HISTORY, "horizon": int(cfg["windows"]["horizon"]),
            "arch": {k: arch[k] for k in sorted(arch)}}  # sorted: the same bytes however the config was ordered


def load_model(path, expect_model: str, cfg: dict, device="cpu"):
    """The trained model ``expect_model`` from ``path`` (eval mode) and its metadata.

    The file must hold that model, made as the current config ``cfg`` says: its frames' image size and hull
    scale, the windows' history and horizon (where ``cfg`` has a ``windows`` section, which planning lacks) and
    its architecture (where ``cfg`` has the model's ``models`` section). Anything else stops naming both values.
    """
    obj = load_checkpoint(path, MODEL_FORMAT)
    name = obj["model"]
    if name != expect_model:
        raise CheckpointError(f"{path}: holds model {name!r}, expected {expect_model!r}")
    want = {**frames_of(cfg), "history": HISTORY}
    if "windows" in cfg:
        want["horizon"] = int(cfg["windows"]["horizon"])
    if name in cfg.get("models", {}):
        want["arch"] = model_section(cfg, name)
    for key, value in want.items():
        if obj[key] != value:
            what = {"image_size": "image size", "hull_scale": "the hull drawn at scale",
                    "arch": "architecture"}.get(key, key)
            raise CheckpointError(f"{path}: model made with {what} {obj[key]}, but the config says {value}")
    model = build(name, obj["arch"])
    try:
        model.load_state_dict(obj["model_state"])
    except RuntimeError as e:
        raise CheckpointError(f"{path}: weights do not fit model {name!r} ({e})") from None
    return model.to(device).eval(), obj
