"""The run manifest, ``results/manifest.json``: what made a run, for a reviewer who compares it with another.

Written by the claims rule beside ``results/claims.csv`` (``flowmo manifest``). It records

* ``repository``: the commit of the workflow's checkout and whether its tree was clean (``git status``: every
  change to a tracked file and every file git neither tracks nor ignores, listed in ``changes``); where the
  checkout is not a git repository of its own (a copy, an unpacked archive) or git is missing, ``commit``,
  ``clean`` and ``changes`` are null and ``reason`` says why;
* ``profile``: the config files the run merged, in order (repository-relative where they lie in it), the
  profile they make (``flowmo.claims.verdicts.profile_name``), the run config's fingerprint (the hash that names
  ``.snakemake/flowmo/config-<hash>.json``, ``flowmo.config.write_run_config``), whether merging the files gives
  that config (not where ``--config`` changed a value on the command line) and the training seeds;
* ``machine``: the CPU's model, its vector flags (AVX2, AVX-512 and the rest, from ``/proc/cpuinfo``; null on a
  system without it), the kernels torch picked for it, its logical cores, and the GPUs this job sees, with the
  driver (torch.cuda, or nvidia-smi; null without one);
* ``software``: the Python, torch, numpy, Snakemake and flowmo versions;
* ``code``: the sha256 of every file of the code that makes results (``CODE_FOLDERS``: the package, the
  workflow, the config files; git's tracked files where the checkout is a git repository, else every file), and
  one sha256 of them all, so ``flowmo compare`` can say how many of them differ from a checkout's;
* ``models``: each model file's model, training seed, steps, the device it was trained on (``trained_on``) and
  its sha256.

It holds no time and no path outside the repository but a config file's that lies there, so the same commit on
the same machine gives the same bytes.
"""

from __future__ import annotations

import json
import os
import platform
import re
import shutil
import subprocess
from importlib import metadata
from pathlib import Path

from flowmo.config import REPO_ROOT

FORMAT = "flowmo-run-manifest"
VERSION = 1
#: The flags of /proc/cpuinfo that name vector instruction sets (x86's "flags", Arm's "Features").
VECTOR_PREFIXES = ("sse", "ssse", "avx", "fma", "f16c", "amx", "asimd", "sve", "neon")
#: The folders of the code that makes results, whose files the manifest hashes (``code``).
CODE_FOLDERS = ("src", "workflow", "config")


def profile_files(configfiles, command_line, root=REPO_ROOT) -> list[str]:
    """The config files a Snakemake run merged, in merge order: the Snakefile's ``configfile:`` first, then the
    ``--configfile`` ones (``workflow.configfiles`` lists the command line's first, ``command_line`` is
    ``workflow.overwrite_configfiles``). Each is repository-relative where it lies in ``root``, else absolute,
    so two ways of naming one file give one name."""
    configfiles, command_line = [str(f) for f in configfiles], [str(f) for f in command_line]
    if configfiles[:len(command_line)] == command_line:
        own = configfiles[len(command_line):]
    else:
        own = [f for f in configfiles if f not in command_line]
    return [_name(f, root) for f in (*own, *command_line)]


def _name(path, root) -> str:
    full = Path(path).absolute().resolve()
    try:
        return full.relative_to(Path(root).resolve()).as_posix()
    except ValueError:
        return str(full)


def _git(root: Path, *args) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}  # the checkout's own git, not a caller's
    return subprocess.run(["git", "--no-optional-locks", "-C", str(root), *args], capture_output=True, text=True,
                          env=env, timeout=60)


def repository(root=REPO_ROOT) -> dict:
    """The checkout's commit and state: ``commit``, ``clean``, ``changes`` (``git status --porcelain`` lines,
    sorted) and ``reason`` (null, or why the first three are null)."""
    root = Path(root).resolve()

    def unknown(reason: str) -> dict:
        return {"commit": None, "clean": None, "changes": None, "reason": reason}

    if shutil.which("git") is None:
        return unknown("git is not installed")
    try:
        top = _git(root, "rev-parse", "--show-toplevel")
        if top.returncode != 0:
            message = (top.stderr.strip().splitlines() or [""])[0]
            return unknown("not a git checkout" if "not a git repository" in message
                           else f"git could not read the checkout: {message}")
        if Path(top.stdout.strip()).resolve() != root:
            return unknown(f"not a git checkout of its own: it lies inside the git repository {top.stdout.strip()}")
        head = _git(root, "rev-parse", "--verify", "-q", "HEAD")
        if head.returncode != 0:
            return unknown("the git checkout has no commit yet")
        status = _git(root, "status", "--porcelain=v1", "--untracked-files=normal")
        if status.returncode != 0:
            return unknown(f"git status failed: {(status.stderr.strip().splitlines() or [''])[0]}")
    except (OSError, subprocess.TimeoutExpired) as e:
        return unknown(f"git did not answer: {type(e).__name__}: {e}")
    changes = sorted(line for line in status.stdout.splitlines() if line.strip())
    return {"commit": head.stdout.strip(), "clean": not changes, "changes": changes, "reason": None}


def _cpuinfo_fields(path="/proc/cpuinfo") -> dict[str, str] | None:
    """The first processor's fields of ``path`` (Linux), by lower-case name; None where it cannot be read."""
    try:
        text = Path(path).read_text(errors="replace")
    except OSError:
        return None
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields.setdefault(key.strip().lower(), value.strip())  # the first processor's
    return fields


def _cpuinfo(path="/proc/cpuinfo", fields: dict | None = None) -> tuple[str | None, list[str] | None]:
    """The CPU's model name and its flags from ``path`` (Linux), or from its ``fields`` already read; (None,
    None) where it cannot be read."""
    fields = (_cpuinfo_fields(path) if fields is None else fields) or {}
    name = next((fields[k] for k in ("model name", "hardware", "cpu model") if fields.get(k)), None)
    flags = fields.get("flags", fields.get("features"))
    return name, (sorted(set(flags.split())) if flags is not None else None)


def _cpu_mhz(fields: dict | None, cpufreq="/sys/devices/system/cpu/cpu0/cpufreq/cpuinfo_max_freq") -> int | None:
    """The CPU's nominal clock [MHz], stable from run to run (unlike ``cpu MHz``, the clock of the moment): the
    kernel's cpufreq maximum where it has one, else, on x86, half the BogoMIPS (the time-stamp counter's rate).
    A virtual machine's model name often says only "AMD EPYC", and the clock tells its kinds apart. ``fields``:
    the cpuinfo's (``_cpuinfo_fields``)."""
    try:
        return round(int(Path(cpufreq).read_text()) / 1000)
    except (OSError, ValueError):
        pass
    fields = fields or {}
    try:
        return round(float(fields["bogomips"]) / 2) if "flags" in fields else None
    except (KeyError, ValueError):
        return None


def machine(cpuinfo="/proc/cpuinfo", cpufreq="/sys/devices/system/cpu/cpu0/cpufreq/cpuinfo_max_freq") -> dict:
    """The CPU (model, clock, vector flags, torch's kernel level, logical cores) and the GPUs this process sees."""
    fields = _cpuinfo_fields(cpuinfo)
    name, flags = _cpuinfo(cpuinfo, fields)
    return {
        "system": platform.system(),
        "arch": platform.machine(),
        "cpu": name or platform.processor() or platform.machine() or None,
        "cpu_mhz": _cpu_mhz(fields, cpufreq),
        "cores": os.cpu_count(),
        "avx2": None if flags is None else "avx2" in flags,
        "avx512": None if flags is None else "avx512f" in flags,
        "avx512_bf16": None if flags is None else "avx512_bf16" in flags,
        "vector_flags": None if flags is None else [f for f in flags if f.startswith(VECTOR_PREFIXES)],
        "torch_cpu_capability": _torch_cpu_capability(),
        "gpus": gpus(),
    }


def _torch_cpu_capability() -> str | None:
    """The vector kernels torch runs on this CPU (``DEFAULT``, ``AVX2``, ``AVX512``; ``ATEN_CPU_CAPABILITY``
    lowers it), on which a float sum's order, and so an output's bytes, depend."""
    try:
        import torch

        return str(torch.backends.cpu.get_cpu_capability())
    except (ImportError, AttributeError, RuntimeError):
        return None


def _nvidia_smi() -> list[tuple[str, str]]:
    exe = shutil.which("nvidia-smi")
    if exe is None:
        return []
    try:
        out = subprocess.run([exe, "--query-gpu=name,driver_version", "--format=csv,noheader"], capture_output=True,
                             text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return []
    if out.returncode != 0:
        return []
    rows = [tuple(part.strip() for part in line.split(",")) for line in out.stdout.splitlines() if line.strip()]
    return [(r[0], r[1]) for r in rows if len(r) >= 2]


def gpus() -> list[dict] | None:
    """Each GPU this process sees: its name and the driver's version (null where nvidia-smi is missing), and the
    CUDA version torch was built with; from torch.cuda, else nvidia-smi's list; null where there is none."""
    smi = _nvidia_smi()
    driver = smi[0][1] if smi else None  # one driver serves every GPU of a machine
    try:
        import torch

        if torch.cuda.is_available():
            return [{"name": torch.cuda.get_device_name(i), "driver": driver, "cuda": torch.version.cuda}
                    for i in range(torch.cuda.device_count())]
    except Exception:  # noqa: BLE001 - a broken CUDA setup records what nvidia-smi sees rather than stopping
        pass
    return [{"name": name, "driver": version, "cuda": None} for name, version in smi] or None


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def software() -> dict:
    """The versions of Python and of the packages that make results, and the builds of their kernels: torch's
    BLAS and CUDA, numpy's BLAS (a float32 sum's order, and so an output's bytes, depends on them)."""
    return {"python": platform.python_version(), **{p: _version(p) for p in ("torch", "numpy", "snakemake",
                                                                             "flowmo")}, **_builds()}


def _builds() -> dict:
    out = {"torch_blas": None, "torch_cuda": None, "numpy_blas": None}
    try:
        import torch

        found = re.search(r"BLAS_INFO=([\w.-]+)", torch.__config__.show())
        out["torch_blas"], out["torch_cuda"] = (found.group(1) if found else None), torch.version.cuda
    except (ImportError, AttributeError):
        pass
    try:
        import numpy as np

        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        out["numpy_blas"] = f"{blas.get('name')} {blas.get('version')}".strip()
    except (ImportError, KeyError, TypeError, AttributeError):
        pass
    return out


def sha256_file(path) -> str:
    """The sha256 of a file's bytes, read in 1 MiB blocks."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _code_paths(root: Path) -> list[str]:
    """The files below ``CODE_FOLDERS`` (repository-relative, sorted): git's tracked ones, else every file but
    Python's caches."""
    if shutil.which("git") is not None and (root / ".git").exists():
        out = _git(root, "ls-files", "-z", "--", *CODE_FOLDERS)
        if out.returncode == 0:
            return sorted(p for p in out.stdout.split("\0") if p and (root / p).is_file())
    return sorted(str(p.relative_to(root)) for folder in CODE_FOLDERS if (root / folder).is_dir()
                  for p in (root / folder).rglob("*") if p.is_file() and "__pycache__" not in p.parts)


def code(root=REPO_ROOT) -> dict:
    """``files``: each code file's sha256 by its repository-relative path (``_code_paths``); ``sha256``: the
    sha256 of those lines ("<sha256>  <path>", sorted), one value for the whole."""
    import hashlib

    root = Path(root).resolve()
    files = {p: sha256_file(root / p) for p in _code_paths(root)}
    whole = hashlib.sha256("".join(f"{h}  {p}\n" for p, h in files.items()).encode()).hexdigest()
    return {"folders": list(CODE_FOLDERS), "sha256": whole, "files": files}


def code_differences(recorded: dict, root=REPO_ROOT) -> dict:
    """The code files whose bytes differ between a manifest's ``code`` and the checkout at ``root``: ``changed``
    (in both, other bytes), ``missing`` (recorded, not in the checkout) and ``added`` (in the checkout only), each
    a sorted list of paths."""
    now = code(root)["files"]
    was = recorded.get("files", {})
    return {"changed": sorted(p for p in was if p in now and now[p] != was[p]),
            "missing": sorted(p for p in was if p not in now), "added": sorted(p for p in now if p not in was)}


def profile(run_config, files, root=REPO_ROOT) -> dict:
    """The profile of the run config ``run_config`` (a ``write_run_config`` file) and the ``files`` it merged."""
    from flowmo.claims.verdicts import profile_name
    from flowmo.config import ConfigError, load, read_run_config

    cfg = read_run_config(run_config)
    gives = None
    if files:
        paths = [p if Path(p).is_absolute() else Path(root) / p for p in files]
        try:
            gives = json.loads(json.dumps(load(paths))) == cfg  # compared as the run config stores it (JSON)
        except ConfigError:
            gives = False
    return {"name": profile_name(cfg), "files": list(files), "fingerprint": Path(run_config).stem.split("-", 1)[1],
            "files_give_fingerprint": gives, "training_seeds": list(cfg["train"]["seeds"])}


def models(files: dict) -> dict:
    """Each model file (by its path as given): its model, training seed, steps, training device and sha256."""
    from flowmo.checkpoints import MODEL_FORMAT, load_checkpoint

    out = {}
    for path in sorted(str(p) for p in files.values()):
        obj = load_checkpoint(path, MODEL_FORMAT)
        out[path] = {"model": obj["model"], "train_seed": int(obj.get("train_seed", 0)), "step": int(obj["step"]),
                     "trained_on": obj.get("trained_on"), "sha256": sha256_file(path)}
    return out


def build_manifest(*configfiles, run_config, repo=None, cpuinfo="/proc/cpuinfo", **model_files) -> dict:
    """The manifest as a dict (``write_manifest`` writes it)."""
    root = REPO_ROOT if repo is None else Path(repo)
    return {"format": FORMAT, "version": VERSION, "repository": repository(root),
            "profile": profile(run_config, [str(f) for f in configfiles], root), "machine": machine(cpuinfo),
            "software": software(), "code": code(root), "models": models(model_files)}


def manifest_text(manifest: dict) -> str:
    return json.dumps(manifest, indent=2, sort_keys=True) + "\n"


def write_manifest(*configfiles, manifest, run_config, repo=None, **model_files) -> str:
    """Write the run manifest to ``manifest`` (atomically) and return its summary line. ``configfiles``: the
    config files the run merged, in order (``profile_files``); ``run_config``: the run config they made;
    ``model_files``: the models whose training device it records (any keys); ``repo``: the workflow's checkout
    (default: the one this package lies in)."""
    from flowmo.io import atomic_write_text

    m = build_manifest(*configfiles, run_config=run_config, repo=repo, **model_files)
    atomic_write_text(manifest, manifest_text(m))
    return summary(m)


def header_lines(m: dict) -> list[str]:
    """A manifest as the results pages open with it: commit, profile, machine and software, a line each."""
    repo, profile, machine, soft = (m.get(k, {}) for k in ("repository", "profile", "machine", "software"))
    commit = repo.get("commit") or "unknown"
    clean = "clean tree" if repo.get("clean") else "uncommitted changes"
    cpu = ", ".join(str(x) for x in (machine.get("cpu"), f"{machine['cpu_mhz']} MHz" if machine.get("cpu_mhz")
                                     else None, f"{machine.get('cores')} cores",
                                     machine.get("torch_cpu_capability")) if x)
    gpus = machine.get("gpus") or []
    return [f"- commit: `{commit[:12]}` ({clean})",
            f"- profile: {profile.get('name', 'unknown')} ({' + '.join(profile.get('files', [])) or 'no files named'})"
            f", training seeds {', '.join(map(str, profile.get('training_seeds', [0])))}",
            f"- machine: {cpu}" + (f"; GPUs: {', '.join(str(g) for g in gpus)}" if gpus else "; no GPU"),
            f"- software: torch {soft.get('torch', '?')}, numpy {soft.get('numpy', '?')}, "
            f"snakemake {soft.get('snakemake', '?')}",
            *([f"- code: {len(code_['files'])} files of {', '.join(code_['folders'])}, sha256 "
               f"`{code_['sha256'][:12]}`"] if (code_ := m.get("code")) else [])]


def summary(m: dict) -> str:
    """One line: commit and state, profile, CPU and GPU, torch."""
    r, p, c = m["repository"], m["profile"], m["machine"]
    where = f"commit {r['commit'][:12]} ({'clean' if r['clean'] else 'with changes'})" if r["commit"] else \
        f"no commit ({r['reason']})"
    gpu = ", ".join(g["name"] for g in c["gpus"]) if c["gpus"] else "no GPU"
    return (f"Manifest: {where}; profile {p['name']} ({' + '.join(p['files']) or 'no config files'}, config "
            f"{p['fingerprint']}); {c['cpu']}, {c['cores']} cores, {gpu}; torch {m['software']['torch']}")
