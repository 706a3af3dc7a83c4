"""The torch device of a stage from its config setting (``train.device``, ``plan.device``)."""

from __future__ import annotations

from flowmo.errors import FlowmoError


class DeviceError(FlowmoError, RuntimeError):
    """A device setting that this machine cannot honour."""


#: "1" in a torch-on-device job's environment: the job stops at its start where torch sees no CUDA device. The
#: workflow sets it for a run given GPUs as a resource (``--resources gpu=N``, as profiles/gpu does), unless the
#: environment already sets it; "0" runs such a run's torch jobs wherever torch runs, the CPU included.
REQUIRE_CUDA_VARIABLE = "FLOWMO_REQUIRE_CUDA"


def cuda_fix() -> str:
    """Why this torch sees no CUDA device and what to do, in one sentence: a CPU build names the install of the
    CUDA build; a CUDA build names the driver."""
    import torch

    if torch.version.cuda is None:
        return (f"this torch ({torch.__version__}) is a CPU build; install the CUDA build of the same version "
                f"with `bash install.sh --gpu`")
    return (f"this torch ({torch.__version__}) is built for CUDA {torch.version.cuda} but finds no usable GPU; "
            f"check that `nvidia-smi` lists one, that the NVIDIA driver is new enough for CUDA "
            f"{torch.version.cuda}, and CUDA_VISIBLE_DEVICES")


def require_cuda(why: str) -> None:
    """Stop, naming ``why`` CUDA was required and the fix, where torch sees no CUDA device."""
    import torch

    if not torch.cuda.is_available():
        raise DeviceError(f"{why}, but torch sees no CUDA device: {cuda_fix()}")


def required_by_run() -> bool:
    """Whether this job's run requires CUDA of its torch jobs (``REQUIRE_CUDA_VARIABLE``)."""
    import os

    return os.environ.get(REQUIRE_CUDA_VARIABLE, "0") == "1"


def resolve_device(setting: str, key: str):
    """``auto``: CUDA where available, else the CPU; ``cpu``; ``cuda`` (refused without a CUDA device, naming
    the fix).

    ``key`` names the setting in the error message.
    """
    import torch

    if setting == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if setting == "cuda":
        require_cuda(f"{key} is 'cuda'")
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


#: The folder of the per-GPU lock files (``FLOWMO_GPU_LOCKS`` overrides it); relative to the workflow's
#: working directory, beside Snakemake's own state.
GPU_LOCKS = ".snakemake/flowmo/gpu-locks"
_held = []  # the open lock file of the GPU this process took; closed (released) when the process ends


def visible_gpus() -> list[str]:
    """The NVIDIA GPUs this process may use, as ``CUDA_VISIBLE_DEVICES`` entries, found without starting CUDA:
    that variable's entries where it is set, else the driver's list in /proc (empty without an NVIDIA driver)."""
    import os

    given = os.environ.get("CUDA_VISIBLE_DEVICES")
    if given is not None:
        return [d.strip() for d in given.split(",") if d.strip()]
    try:
        return [str(i) for i in range(len(os.listdir("/proc/driver/nvidia/gpus")))]
    except OSError:
        return []


def claim_gpu(log=None) -> str | None:
    """Pin this process to one GPU of its own before torch starts CUDA, where more than one is visible.

    Snakemake bounds how many GPU jobs run at once (``resources: gpu=1`` on each such rule, ``--resources
    gpu=N`` in the profile) but says nothing of which GPU a job gets. Each job takes the first GPU whose lock
    file (``GPU_LOCKS``/<gpu>.lock) it can lock, holds the lock until it exits, and sets
    ``CUDA_VISIBLE_DEVICES`` to it alone. With N jobs at most and N GPUs, one is always free; if none is (a run
    given more GPU jobs than GPUs), the job shares the GPU its process id picks, and says so. With one GPU or
    none it does nothing. Returns the GPU taken, or None.
    """
    import fcntl
    import os

    gpus = visible_gpus()
    if len(gpus) <= 1:
        return None
    folder = os.environ.get("FLOWMO_GPU_LOCKS", GPU_LOCKS)
    os.makedirs(folder, exist_ok=True)
    for gpu in gpus:
        f = open(os.path.join(folder, f"{gpu}.lock"), "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _held.append(f)
        os.environ["CUDA_VISIBLE_DEVICES"] = gpu
        if log:
            log(f"GPU {gpu} of {','.join(gpus)} (its lock in {folder})")
        return gpu
    gpu = gpus[os.getpid() % len(gpus)]
    os.environ["CUDA_VISIBLE_DEVICES"] = gpu
    if log:
        log(f"every GPU of {','.join(gpus)} is taken by another job: sharing GPU {gpu} (give the run "
            f"--resources gpu=N with N at most the number of GPUs)")
    return gpu
