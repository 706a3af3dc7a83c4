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
    "params": "results/tables/params.csv",
    "train_data": "results/data/train",
    "test_data": "results/data/test",
    # every other training seed's (seed s: keys prefixed seed<s>_)
    **{f"seed{s}_{key}": path for s in EXTRA_SEEDS for key, path in seed_claim_inputs(seed_dir(s)).items()},
}


rule claims:
    input:
        **CLAIM_INPUTS,
        module=figure_module("claims"),
    output:
        csv="results/claims.csv",
        md=report("results/claims.md", caption="../report/claims.rst", category="Claims"),
    log:
        "results/logs/paper/claims.log",
    benchmark:
        "results/benchmarks/paper/claims.tsv"
    conda:
        CONDA_ENV
    params:
        ins=in_args(CLAIM_INPUTS),
        cfg=job("claims"),
    shell:
        "flowmo claims {params.ins} --out csv={output.csv} --out md={output.md} > {log} 2>&1"


from flowmo.paper.build import paper_inputs

PAPER_TEX = os.path.join(workflow.basedir, "..", "paper", "flowmo-wm.tex")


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
