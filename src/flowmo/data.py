"""Dataset files and their manifest (paper: "Training and Evaluation").

A dataset is a directory holding one ``.npy`` file per column and a
``manifest.json`` that names every column (file, dtype, shape, meaning,
field names) and carries the sha256 of every file.  Datasets store simulator
state, never images: frames are rendered online from ``states``.  Columns:

=============  ==================  ==============================================================
states         (n, T+1, 9) f8      [x, y, psi, u, v, r, f1, f2, f3] (flowmo.sim.STATE_NAMES)
actions        (n, T, 3) f8        executed thruster commands in [-1, 1] (twin: action[2] = 0)
local_flow     (n, T+1, 2) f8      flow velocity at each state's position (analysis only)
drift          (n, 3) f8           episode drift summary: mean flow (vx, vy) and mean flow speed
                                   along the episode's states (analysis only)
params         (n, 10) f8          physical parameters (flowmo.sim.PARAM_NAMES)
boat           (n,) i1             index into flowmo.sim.BOATS
mode           (n,) i1             index into flowmo.sim.episodes.MODES
flow_family    (n,) i1             index into flowmo.sim.FLOW_FAMILIES
flow_params    (n, P) f8           flow-instance parameters, NaN-padded; names per family in the
                                   manifest's ``flow_param_names``
episode        (n,) i8             episode index within the split
seed           (n,) u8             the episode's derived seed
=============  ==================  ==============================================================

``load_dataset`` verifies the manifest against the files and refuses a
missing, truncated, tampered or mismatched file with a ``DatasetError`` that
names the file and what is wrong.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flowmo.errors import FlowmoError
from flowmo.io import atomic_dir
from flowmo.names import BOATS, FLOW_FAMILIES, SPLITS, VALIDATION
from flowmo.sim import PARAM_NAMES, STATE_NAMES
from flowmo.sim.episodes import MODES, sample_episode, simulate

FORMAT = "flowmo-dataset"
VERSION = 1
CHUNK = 4096  # episodes simulated per batch

DESCRIPTIONS = {
    "states": ("simulator state per step, T+1 states including the initial one", list(STATE_NAMES)),
    "actions": ("executed thruster commands per step, in [-1, 1]; twin boats have action[2] = 0", ["a1", "a2", "a3"]),
    "local_flow": ("flow velocity at each state's position [m/s] (analysis only)", ["vx", "vy"]),
    "drift": ("episode drift summary over the episode's states (analysis only)", ["mean_vx", "mean_vy", "mean_speed"]),
    "params": ("physical parameters of the episode's boat", list(PARAM_NAMES)),
    "boat": ("morphology, index into vocab.boat", None),
    "mode": ("trajectory-generation mode, index into vocab.mode", None),
    "flow_family": ("flow family, index into vocab.flow_family", None),
    "flow_params": ("flow-instance parameters, NaN-padded; names in flow_param_names[family]", None),
    "episode": ("episode index within the split", None),
    "seed": ("the episode's seed, derived from (master seed, split, episode)", None),
}


class DatasetError(FlowmoError, RuntimeError):
    """A dataset directory that does not match its manifest."""


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()


#: The prefix of a split outside the training distribution: ``ood/<name>`` is ``ood.splits.<name>``.
OOD = "ood/"


def split_config(cfg: dict, split: str) -> tuple[dict, int]:
    """The sections ``seed``, ``sim`` and ``data`` an episode of ``split`` is drawn under, and the split's episode
    count. A training or test split takes ``cfg``'s own; the validation split is drawn like the test split
    (its sections and ``data.test_episodes``) from seeds of its own; an ``ood/<name>`` split takes
    ``ood.splits.<name>``'s ranges merged over ``sim.flows`` and its families, equally weighted, as
    ``data.flow_families``."""
    if split in SPLITS:
        return {k: cfg[k] for k in ("seed", "sim", "data")}, int(cfg["data"][f"{split}_episodes"])
    if split == VALIDATION:
        return {k: cfg[k] for k in ("seed", "sim", "data")}, int(cfg["data"]["test_episodes"])
    name = split[len(OOD):] if split.startswith(OOD) else None
    splits = cfg.get("ood", {}).get("splits", {})
    if name not in splits:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}, {VALIDATION!r} or ood/<name> for a "
                         f"name of ood.splits ({', '.join(splits) or 'none configured'})")
    from flowmo.config import merge

    ood = splits[name]
    sim = {**cfg["sim"], "flows": merge(cfg["sim"]["flows"], ood["flows"])}
    data = {**cfg["data"], "flow_families": {f: int(f in ood["families"]) for f in FLOW_FAMILIES}}
    return {"seed": cfg["seed"], "sim": sim, "data": data}, int(ood["episodes"])


def build_episodes(cfg: dict, split: str) -> tuple[dict[str, np.ndarray], dict[str, list[str]]]:
    """Sample and simulate every episode of ``split`` (``split_config``): the dataset's columns, plus
    flow-parameter names. Each episode draws from its own seed, (master seed, split, index)."""
    drawn, n = split_config(cfg, split)
    sim, data = drawn["sim"], drawn["data"]
    specs = [sample_episode(cfg["seed"], split, i, sim, data) for i in range(n)]
    parts = [simulate(specs[i:i + CHUNK], sim["dt"], sim["substeps"]) for i in range(0, n, CHUNK)]
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    speed = np.hypot(cols["local_flow"][..., 0], cols["local_flow"][..., 1])
    cols["drift"] = np.concatenate([cols["local_flow"].mean(axis=1), speed.mean(axis=1, keepdims=True)], axis=1)
    cols["params"] = np.stack([s.params.values for s in specs])
    cols["boat"] = np.array([BOATS.index(s.boat) for s in specs], dtype=np.int8)
    cols["mode"] = np.array([MODES.index(s.mode) for s in specs], dtype=np.int8)
    cols["flow_family"] = np.array([FLOW_FAMILIES.index(s.flow.family) for s in specs], dtype=np.int8)
    vecs = [s.flow.param_vector() for s in specs]
    fp = np.full((n, max(1, max(v.size for v in vecs))), np.nan)
    for i, v in enumerate(vecs):  # ragged rows, once per episode at write time
        fp[i, : v.size] = v
    cols["flow_params"] = fp
    cols["episode"] = np.arange(n, dtype=np.int64)
    cols["seed"] = np.array([s.seed for s in specs], dtype=np.uint64)
    names = {}
    for s in specs:
        names.setdefault(s.flow.family, s.flow.param_names())
    return cols, {f: names[f] for f in FLOW_FAMILIES if f in names}


def generate_ood_dataset(cfg: dict, ood: str, dataset: str | Path, log=print) -> Path:
    """Generate the split ``ood.splits.<ood>``, outside the training distribution (``split_config``)."""
    return generate_dataset(cfg, OOD + ood, dataset, log)


def generate_dataset(cfg: dict, split: str, dataset: str | Path, log=print) -> Path:
    """Generate ``split`` from ``cfg`` (sections seed, sim, data) into the directory ``dataset``, atomically."""
    t0 = time.perf_counter()
    cols, flow_names = build_episodes(cfg, split)
    drawn, _ = split_config(cfg, split)
    t_sim = time.perf_counter() - t0
    out = Path(dataset)
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "split": split,
        "n_episodes": int(cols["states"].shape[0]),
        "steps": int(cols["actions"].shape[1]),
        "dt": float(cfg["sim"]["dt"]),
        "substeps": int(cfg["sim"]["substeps"]),
        "seed": int(cfg["seed"]),
        "config": drawn,
        "vocab": {"boat": list(BOATS), "mode": list(MODES), "flow_family": list(FLOW_FAMILIES)},
        "flow_param_names": flow_names,
        "columns": {},
    }
    with atomic_dir(out) as tmp:
        for name, arr in cols.items():
            f = tmp / f"{name}.npy"
            np.save(f, np.ascontiguousarray(arr), allow_pickle=False)
            desc, fields = DESCRIPTIONS[name]
            manifest["columns"][name] = {
                "file": f.name,
                "dtype": arr.dtype.str,
                "shape": list(arr.shape),
                "sha256": _sha256(f),
                "description": desc,
                **({"fields": fields} if fields else {}),
            }
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    n, T = manifest["n_episodes"], manifest["steps"]
    log(f"{split}: {n} episodes x {T} steps = {n * T} transitions, {n * (T + 1)} states "
        f"in {t_sim:.2f} s ({n * T / max(t_sim, 1e-9):,.0f} vehicle-steps/s) -> {out}")
    for key, vocab in (("boat", BOATS), ("mode", MODES), ("flow_family", FLOW_FAMILIES)):
        counts = np.bincount(cols[key], minlength=len(vocab))
        log(f"  {key}: " + ", ".join(f"{v}={c}" for v, c in zip(vocab, counts)))
    return out


def dataset_flows(ds: Dataset) -> list:
    """Each episode's flow instance (``flowmo.sim.flows.Flow``), rebuilt from its ``flow_family`` and
    ``flow_params`` columns and the manifest's parameter names."""
    from flowmo.sim.flows import Flow

    names = ds.manifest["flow_param_names"]
    flows = []
    for fam, row in zip(ds["flow_family"], ds["flow_params"]):
        family = FLOW_FAMILIES[int(fam)]
        params: dict = {}
        for name, value in zip(names.get(family, []), row):
            params.setdefault(name.split("[")[0], []).append((name, value))
        flows.append(Flow(family, {k: np.asarray(v[0][1] if v[0][0] == k else [x for _, x in v], dtype=np.float64)
                                   for k, v in params.items()}))
    return flows


@dataclass
class Dataset:
    """A verified dataset: ``columns`` maps names to arrays, ``manifest`` is the parsed manifest."""

    path: Path
    manifest: dict
    columns: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def n_episodes(self) -> int:
        return self.manifest["n_episodes"]

    @property
    def steps(self) -> int:
        return self.manifest["steps"]


def load_dataset(path: str | Path, expect: dict | None = None) -> Dataset:
    """Load and verify a dataset directory.

    ``expect``: manifest entries that must match (for example ``{"split": "test",
    "steps": 300}``), so that a dataset made under another config is refused.
    """
    path = Path(path)
    mpath = path / "manifest.json"
    if not mpath.is_file():
        raise DatasetError(f"{mpath}: missing; {path} is not a flowmo dataset (or its generation did not finish)")
    try:
        manifest = json.loads(mpath.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DatasetError(f"{mpath}: not valid JSON ({e})") from None
    if manifest.get("format") != FORMAT or manifest.get("version") != VERSION:
        raise DatasetError(f"{mpath}: format {manifest.get('format')!r} version {manifest.get('version')!r}, "
                           f"expected {FORMAT!r} version {VERSION}")
    for k, v in (expect or {}).items():
        if manifest.get(k) != v:
            raise DatasetError(f"{mpath}: {k} is {manifest.get(k)!r}, expected {v!r} "
                               "(dataset made under another config?)")
    missing = set(DESCRIPTIONS) - set(manifest.get("columns", {}))
    if missing:
        raise DatasetError(f"{mpath}: columns {sorted(missing)} are missing from the manifest")
    columns = {}
    for name, meta in manifest["columns"].items():
        f = path / meta["file"]
        if not f.is_file():
            raise DatasetError(f"{f}: missing (listed in the manifest as column {name!r})")
        digest = _sha256(f)
        if digest != meta["sha256"]:
            raise DatasetError(f"{f}: sha256 {digest[:12]}... does not match the manifest's {meta['sha256'][:12]}... "
                               "(file truncated, modified or from another dataset)")
        try:
            arr = np.load(f, allow_pickle=False)
        except (ValueError, OSError, EOFError) as e:
            raise DatasetError(f"{f}: unreadable .npy ({e})") from None
        if arr.dtype.str != meta["dtype"] or list(arr.shape) != meta["shape"]:
            raise DatasetError(f"{f}: dtype {arr.dtype.str} shape {list(arr.shape)} but the manifest says "
                               f"{meta['dtype']} {meta['shape']}")
        columns[name] = arr
    n = manifest["n_episodes"]
    bad = [k for k, a in columns.items() if a.shape[0] != n]
    if bad:
        raise DatasetError(f"{mpath}: columns {bad} do not have n_episodes = {n} rows")
    return Dataset(path, manifest, columns)


def describe_dataset(dataset: str | Path) -> str:
    """A dataset verified against its manifest, summarized: size, columns and the counts of each category."""
    ds = load_dataset(dataset)
    m = ds.manifest
    lines = [f"{ds.path}: verified, split {m['split']}, {m['n_episodes']} episodes x {m['steps']} steps, dt {m['dt']}"]
    for name, meta in m["columns"].items():
        lines.append(f"  {name:12s} {meta['dtype']:5s} {str(tuple(meta['shape'])):18s} {meta['description']}")
    for key in ("boat", "mode", "flow_family"):
        vocab = m["vocab"][key]
        counts = np.bincount(ds[key], minlength=len(vocab))
        lines.append(f"  {key}: " + ", ".join(f"{v}={c}" for v, c in zip(vocab, counts)))
    return "\n".join(lines) + "\n"
