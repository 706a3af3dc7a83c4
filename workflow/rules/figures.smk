# Every table and figure of the paper from the results files (no rule here trains, evaluates or plans).
# Each output is a file target (`snakemake --cores 2 figures/failure_by_flow.pdf`) and a named rule
# (`snakemake --cores 2 fig_failure_by_flow`); the module that draws it is an input, so editing one
# figure's code rebuilds that figure only.


rule tab_planning:
    input:
        summary="results/plan/summary.csv",
        module=figure_module("tab_planning"),
    output:
        tex=report("results/tables/planning.tex", caption="../report/planning.rst", category="Tables"),
        csv="results/tables/planning.csv",
        md="results/tables/planning.md",
    log:
        "results/logs/figures/tab_planning.log",
    benchmark:
        "results/benchmarks/figures/tab_planning.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo tab-planning --in summary={input.summary} --out tex={output.tex} --out csv={output.csv} "
        "--out md={output.md} > {log} 2>&1"


rule tab_ablation:
    input:
        ablation="results/eval/ablation.csv",
        module=figure_module("tab_ablation"),
    output:
        tex="results/tables/ablation.tex",
        csv=report("results/tables/ablation.csv", caption="../report/ablation.rst", category="Tables"),
        md="results/tables/ablation.md",
    log:
        "results/logs/figures/tab_ablation.log",
    benchmark:
        "results/benchmarks/figures/tab_ablation.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo tab-ablation --in ablation={input.ablation} --out tex={output.tex} --out csv={output.csv} "
        "--out md={output.md} > {log} 2>&1"


rule tab_probes:
    input:
        probes="results/eval/probes.csv",
        module=figure_module("tab_probes"),
    output:
        tex="results/tables/probes.tex",
        csv=report("results/tables/probes.csv", caption="../report/probes.rst", category="Tables"),
        md="results/tables/probes.md",
    log:
        "results/logs/figures/tab_probes.log",
    benchmark:
        "results/benchmarks/figures/tab_probes.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo tab-probes --in probes={input.probes} --out tex={output.tex} --out csv={output.csv} "
        "--out md={output.md} > {log} 2>&1"


rule tab_params:
    input:
        params="results/tables/params.csv",
        module=figure_module("tab_params"),
    output:
        tex="results/tables/params.tex",
        md=report("results/tables/params.md", caption="../report/params.rst", category="Tables"),
    log:
        "results/logs/figures/tab_params.log",
    benchmark:
        "results/benchmarks/figures/tab_params.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo tab-params --in params={input.params} --out tex={output.tex} --out md={output.md} " "> {log} 2>&1"


rule fig_prediction_success:
    input:
        prediction="results/eval/prediction.csv",
        summary="results/plan/summary.csv",
        module=figure_module("fig_prediction_success"),
    output:
        pdf="figures/prediction_success.pdf",
        png=report("figures/prediction_success.png", caption="../report/prediction_success.rst", category="Figures"),
    log:
        "results/logs/figures/fig_prediction_success.log",
    benchmark:
        "results/benchmarks/figures/fig_prediction_success.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo fig-prediction-success --in prediction={input.prediction} --in summary={input.summary} "
        "--out pdf={output.pdf} --out png={output.png} > {log} 2>&1"


rule fig_failure_by_flow:
    input:
        summary="results/plan/summary.csv",
        module=figure_module("fig_failure_by_flow"),
    output:
        pdf="figures/failure_by_flow.pdf",
        png=report("figures/failure_by_flow.png", caption="../report/failure_by_flow.rst", category="Figures"),
    log:
        "results/logs/figures/fig_failure_by_flow.log",
    benchmark:
        "results/benchmarks/figures/fig_failure_by_flow.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo fig-failure-by-flow --in summary={input.summary} --out pdf={output.pdf} --out png={output.png} "
        "> {log} 2>&1"


rule fig_los_calibration:
    input:
        calibration="results/plan/los_calibration.csv",
        module=figure_module("fig_los_calibration"),
    output:
        pdf=report("figures/los_calibration.pdf", caption="../report/los_calibration.rst", category="Figures"),
        png="figures/los_calibration.png",
    log:
        "results/logs/figures/fig_los_calibration.log",
    benchmark:
        "results/benchmarks/figures/fig_los_calibration.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo fig-los-calibration --in calibration={input.calibration} --out pdf={output.pdf} "
        "--out png={output.png} > {log} 2>&1"


rule fig_failure_by_strength:
    input:
        table="results/plan/failure_by_strength.csv",
        module=figure_module("fig_failure_by_strength"),
    output:
        pdf="figures/failure_by_strength.pdf",
        png=report("figures/failure_by_strength.png", caption="../report/failure_by_strength.rst", category="Figures"),
    log:
        "results/logs/figures/fig_failure_by_strength.log",
    benchmark:
        "results/benchmarks/figures/fig_failure_by_strength.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo fig-failure-by-strength --in table={input.table} --out pdf={output.pdf} --out png={output.png} "
        "> {log} 2>&1"


rule fig_qualitative_rollouts:
    input:
        unpack(qualitative_inputs),
        module=figure_module("fig_qualitative_rollouts"),
    output:
        pdf="figures/qualitative_rollouts.pdf",
        png=report("figures/qualitative_rollouts.png", caption="../report/qualitative_rollouts.rst", category="Figures"),
    log:
        "results/logs/figures/fig_qualitative_rollouts.log",
    benchmark:
        "results/benchmarks/figures/fig_qualitative_rollouts.tsv"
    conda:
        CONDA_ENV
    params:
        cells=lambda wc: in_args(qualitative_inputs()),
        cfg=job("fig_qualitative_rollouts"),
    shell:
        "flowmo fig-qualitative-rollouts {params.cells} --out pdf={output.pdf} --out png={output.png} " "> {log} 2>&1"


rule fig_experimental_setup:
    input:
        module=figure_module("fig_experimental_setup"),
    output:
        pdf="figures/experimental_setup.pdf",
        png=report("figures/experimental_setup.png", caption="../report/experimental_setup.rst", category="Figures"),
    log:
        "results/logs/figures/fig_experimental_setup.log",
    benchmark:
        "results/benchmarks/figures/fig_experimental_setup.tsv"
    conda:
        CONDA_ENV
    params:
        cfg=job("fig_experimental_setup"),
    shell:
        "flowmo fig-experimental-setup --out pdf={output.pdf} --out png={output.png} " "> {log} 2>&1"


rule fig_architecture:
    input:
        module=figure_module("fig_architecture"),
    output:
        pdf="figures/architecture.pdf",
        png=report("figures/architecture.png", caption="../report/architecture.rst", category="Figures"),
    log:
        "results/logs/figures/fig_architecture.log",
    benchmark:
        "results/benchmarks/figures/fig_architecture.tsv"
    conda:
        CONDA_ENV
    params:
        cfg=job("fig_architecture"),
    shell:
        "flowmo fig-architecture --out pdf={output.pdf} --out png={output.png} --threads {threads} " "> {log} 2>&1"
