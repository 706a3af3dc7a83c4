# The paper rebuilt around the generated figures and tables, its numbers as macros, and the claims check.

NUMBER_INPUTS = {
    "prediction_summary": "results/eval/prediction_summary.csv",
    "ablation": "results/eval/ablation.csv",
    "probes": "results/eval/probes.csv",
    "plan_summary": "results/plan/summary.csv",
    "params": "results/tables/params.csv",
}


rule paper_numbers:
    input:
        **NUMBER_INPUTS,
        **MODEL_FILES,
        claims="results/claims.csv",
        train_data="results/data/train",
        test_data="results/data/test",
        module=figure_module("paper_numbers"),
    output:
        "paper/generated/numbers.tex",
    log:
        "results/logs/paper/paper_numbers.log",
    benchmark:
        "results/benchmarks/paper/paper_numbers.tsv"
    conda:
        CONDA_ENV
    params:
        ins=in_args(
            {
                **NUMBER_INPUTS,
                "claims": "results/claims.csv",
                "train_data": "results/data/train",
                "test_data": "results/data/test",
                **MODEL_FILES,
            }
        ),
        cfg=job("paper_numbers"),
    shell:
        "flowmo paper-numbers {params.ins} --out tex={output} > {log} 2>&1"


CLAIM_INPUTS = {
    **seed_claim_inputs("results"),
    "probes": "results/eval/probes.csv",
    "flow_strength": "results/plan/flow_strength.csv",
    "ceiling_episodes": "results/plan/ceiling_episodes.csv",
    "ood_summary": "results/eval/ood_summary.csv",
    "params": "results/tables/params.csv",
    "train_data": "results/data/train",
    "test_data": "results/data/test",
    # every other training seed's (seed s: keys prefixed seed<s>_)
    **{f"seed{s}_{key}": path for s in EXTRA_SEEDS for key, path in seed_claim_inputs(seed_dir(s)).items()},
}


import shlex
from flowmo.manifest import profile_files

# The run manifest's inputs (flowmo.manifest): the config files this run merged, in order, the run config they
# made (its name is its hash: a config change reruns the rule) and every model file, for its training device.
MANIFEST_MODELS = {**MODEL_FILES, **{f"{m}_seed{s}": path for (m, s), path in EXTRA_MODEL_FILES.items()}}
PROFILE_FILES = profile_files(workflow.configfiles, workflow.overwrite_configfiles)
RUN_CONFIG = os.environ[RUN_CONFIG_VARIABLE]
MANIFEST_ARGS = " ".join([*map(shlex.quote, PROFILE_FILES), in_args(MANIFEST_MODELS), f"--in run_config={RUN_CONFIG}"])


rule claims:
    input:
        **CLAIM_INPUTS,
        **{f"model_{key}": path for key, path in MANIFEST_MODELS.items()},
        module=figure_module("claims"),
        manifest_module=figure_module("manifest"),
    output:
        csv="results/claims.csv",
        md=report("results/claims.md", caption="../report/claims.rst", category="Claims"),
        manifest="results/manifest.json",
    log:
        "results/logs/paper/claims.log",
    benchmark:
        "results/benchmarks/paper/claims.tsv"
    conda:
        CONDA_ENV
    params:
        ins=in_args(CLAIM_INPUTS),
        cfg=job("claims"),
        manifest=MANIFEST_ARGS,
    shell:
        "flowmo manifest {params.manifest} --out manifest={output.manifest} > {log} 2>&1 && "
        "flowmo claims {params.ins} --in manifest={output.manifest} --out csv={output.csv} --out md={output.md} "
        ">> {log} 2>&1"


# The run's results page: its commit, profile and machine, its headline numbers beside the paper's and the distance
# between them, from the summaries a reference keeps (flowmo.summary).
rule summary:
    input:
        prediction="results/eval/prediction.csv",
        planning="results/plan/summary.csv",
        ceiling="results/plan/ceiling_summary.csv",
        claims="results/claims.csv",
        manifest="results/manifest.json",
        module=figure_module("summary"),
    output:
        "results/summary.md",
    log:
        "results/logs/paper/summary.log",
    benchmark:
        "results/benchmarks/paper/summary.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo summary --in results=results --out md={output} > {log} 2>&1"


from flowmo.paper.build import paper_inputs

PAPER_TEX = here(os.path.join(workflow.basedir, "..", "paper", "flowmo-wm.tex"))


# The tables and figures the source includes (flowmo.paper.build.paper_inputs), not every one the workflow makes.
rule paper:
    input:
        **paper_inputs(PAPER_TEX),
        tex=PAPER_TEX,
        numbers="paper/generated/numbers.tex",
    output:
        "paper/flowmo-wm.pdf",
    log:
        main="results/logs/paper/paper.log",
        latex="results/logs/paper/latex.log",
    benchmark:
        "results/benchmarks/paper/paper.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo paper --in tex={input.tex} --out pdf={output} --out latex_log={log.latex} > {log.main} 2>&1"
