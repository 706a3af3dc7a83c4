"""The ``flowmo`` command: one verb per stage of ``flowmo.stages``, each a thin call into the library.

A verb is its stage's name with dashes. It calls the stage's library function with

* ``cfg``: the stage's job config (``flowmo.stages.job_config``), either from the workflow's run config,
  validated when the workflow started (its path in ``$FLOWMO_RUN_CONFIG``, which the workflow sets for its
  jobs, or ``--run-config``), or, by hand, from ``--configfile`` profiles merged in order and validated here;
* the job's identities (``--model``, ``--method``, ``--boat`` ...);
* ``--in KEY=PATH`` and ``--out KEY=PATH`` as keyword arguments, and bare paths as positional ones.

For example::

    flowmo generate-dataset --split test --out dataset=results/data/test --configfile config/config.yaml
    flowmo inspect-dataset --in dataset=results/data/test

A function that returns text (a summary line) has it printed.

Beside the stages, the tools for a person (``flowmo.tools.TOOLS``: ``flowmo compare``, ``flowmo time-split``,
``flowmo calibrate-los``, ``flowmo device-check``, ``flowmo estimate``, ``flowmo reference``, ``flowmo docs``),
each with its own options (``flowmo VERB --help``).
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import os
import sys

from flowmo.config import RUN_CONFIG_VARIABLE
from flowmo.errors import FlowmoError
from flowmo.stages import IDENTITIES, STAGES, job_config
from flowmo.tools import TOOLS


class UsageError(FlowmoError, ValueError):
    pass


def _pairs(items, flag) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.replace("/", "_").isidentifier() or not value:
            raise UsageError(f"{flag} {item!r} is not KEY=PATH")
        if key in out:
            raise UsageError(f"{flag} {key} is given twice")
        out[key] = value
    return out


def _config(args, stage):
    from flowmo.config import ConfigError, load, read_run_config

    if not STAGES[stage].sections:
        if args.run_config or args.configfile:
            raise ConfigError(f"{stage} reads no config; drop --run-config/--configfile")
        return None
    if args.run_config and args.configfile:
        raise ConfigError("give the config as --run-config FILE or as --configfile PROFILE (repeatable), not both")
    run_config = None if args.configfile else args.run_config or os.environ.get(RUN_CONFIG_VARIABLE)
    if not run_config and not args.configfile:
        raise ConfigError("no config: give --configfile PROFILE (repeatable; e.g. --configfile config/config.yaml)")
    print(f"config: {run_config or ' + '.join(args.configfile)}", flush=True)
    cfg = read_run_config(run_config) if run_config else load(args.configfile)
    return job_config(cfg, stage, **{k: getattr(args, k) for k in STAGES[stage].ids})


def run(stage: str, args) -> None:
    st = STAGES[stage]
    if st.device:  # before torch starts CUDA: one GPU of its own where there are several
        from flowmo.device import REQUIRE_CUDA_VARIABLE, claim_gpu, require_cuda, required_by_run

        claim_gpu(log=lambda message: print(message, flush=True))
        if required_by_run():  # a run given GPUs stops at its first torch job rather than train on the CPU
            require_cuda(f"this run was given GPUs (--resources gpu=N, as profiles/gpu gives; "
                         f"{REQUIRE_CUDA_VARIABLE}=0 runs its torch jobs on the CPU anyway)")
    if st.torch and args.threads:
        import torch

        torch.set_num_threads(args.threads)
    module, name = st.function.split(":")
    fn = getattr(importlib.import_module(module), name)
    kwargs = {**{k: getattr(args, k) for k in st.ids}, **_pairs(args.inputs, "--in"), **_pairs(args.outputs, "--out")}
    cfg = _config(args, stage)
    signature = inspect.signature(fn)
    params = signature.parameters
    if cfg is not None:
        kwargs["cfg"] = cfg
    if "log" in params:
        kwargs["log"] = lambda message: print(message, flush=True)
    wants = ", ".join(p for p in params if p not in ("cfg", "log", *st.ids))
    takes_any = any(p.kind is p.VAR_KEYWORD for p in params.values())
    unknown = sorted(set(kwargs) - set(params)) if not takes_any else []
    if unknown:
        raise UsageError(f"{stage}: unknown input or output {', '.join(unknown)} (it takes {wants})")
    try:
        signature.bind(*args.paths, **kwargs)
    except TypeError as e:
        raise UsageError(f"{stage}: {e} (it takes {wants})") from None
    result = fn(*args.paths, **kwargs)
    if isinstance(result, str):
        print(result, end="" if result.endswith("\n") else "\n", flush=True)


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="flowmo", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="verb", required=True)
    for stage, st in STAGES.items():
        p = sub.add_parser(stage.replace("_", "-"), help=st.help)
        p.set_defaults(stage=stage, run_config=None, configfile=[], threads=None)
        for key in st.ids:
            if IDENTITIES[key] is None:  # the training seed: an integer, 0 where not given
                p.add_argument(f"--{key.replace('_', '-')}", dest=key, type=int, default=0, metavar="N",
                               help="training seed, one of train.seeds (default 0)")
            elif IDENTITIES[key] is str:  # a split outside the training distribution: a name of ood.splits
                p.add_argument(f"--{key}", required=True, metavar="NAME", help="a split name of ood.splits")
            else:
                p.add_argument(f"--{key}", required=True, choices=IDENTITIES[key])
        p.add_argument("paths", nargs="*", help="input files given by position (where the stage takes a list)")
        p.add_argument("--in", dest="inputs", action="append", default=[], metavar="KEY=PATH", help="an input")
        p.add_argument("--out", dest="outputs", action="append", default=[], metavar="KEY=PATH", help="an output")
        if st.sections:
            p.add_argument("--run-config", help=f"a workflow's run config (default: ${RUN_CONFIG_VARIABLE})")
            p.add_argument("--configfile", action="append", default=[],
                           help="YAML profile; repeat to merge in order (config/config.yaml first)")
        if st.torch:
            p.add_argument("--threads", type=int, help="torch threads (the rule's `threads`)")
    for verb, (_, help_text) in TOOLS.items():  # listed here; parsed by the tool's own parser (tool_parser)
        sub.add_parser(verb, help=help_text, add_help=False)
    return top


def tool_parser(verb: str):
    """A tool's parser and module: imported only when the tool runs, so its heavy imports cost the stages
    nothing."""
    module = importlib.import_module(TOOLS[verb][0])
    p = argparse.ArgumentParser(prog=f"flowmo {verb}", description=module.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    module.add_arguments(p)
    return p, module


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in TOOLS:
        p, module = tool_parser(argv[0])
        args = p.parse_args(argv[1:])
        try:
            return module.main(args)
        except FlowmoError as e:
            print(f"flowmo {argv[0]}: error: {e}", file=sys.stderr)
            return 2
    args = parser().parse_args(argv)
    try:
        run(args.stage, args)
    except FlowmoError as e:
        print(f"flowmo {args.verb}: error: {e}", file=sys.stderr)
        return 2
    except (MemoryError, RuntimeError) as e:  # an out-of-memory error no stage caught: name the settings
        from flowmo.memory import is_oom

        if not (isinstance(e, MemoryError) or is_oom(e)):
            raise
        print(f"flowmo {args.verb}: error: out of memory ({str(e).splitlines()[0][:200]}); lower this stage's "
              f"batch settings (train.micro_batch, eval.batch, plan.planner.candidates, plan.episodes) or free "
              f"memory on the device", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
