# Every table and figure of the paper from the results files (no rule here trains, evaluates or plans): one rule
# for the figures and one for the tables, by wildcard. What each reads, its caption and the config it reads come
# from their one list (flowmo.figures.FIGURES, TABLES; the helpers in common.smk). Each output is a file target,
# as in `.venv/bin/snakemake --cores 2 figures/failure_by_flow.pdf`; the module that draws it and every project
# module it imports (flowmo.stages.module_files, found from the code) are inputs, so an edit rebuilds exactly the
# outputs whose code it is.


rule figure:
    input:
        unpack(output_inputs("fig")),
        module=output_module("fig"),
    output:
        pdf="figures/{figure}.pdf",
        png=report("figures/{figure}.png", caption="../report/caption.rst", category="Figures"),
    log:
        "results/logs/figures/fig_{figure}.log",
    benchmark:
        "results/benchmarks/figures/fig_{figure}.tsv"
    wildcard_constraints:
        figure="|".join(FIGURE_NAMES),
    conda:
        CONDA_ENV
    params:
        **output_params("fig"),
    shell:
        "flowmo {params.call} --out pdf={output.pdf} --out png={output.png} > {log} 2>&1"


rule table:
    input:
        unpack(output_inputs("tab")),
        module=output_module("tab"),
    output:
        tex="results/tables/{table}.tex",
        csv=report("results/tables/{table}.csv", caption="../report/caption.rst", category="Tables"),
        md="results/tables/{table}.md",
    log:
        "results/logs/figures/tab_{table}.log",
    benchmark:
        "results/benchmarks/figures/tab_{table}.tsv"
    wildcard_constraints:
        table="|".join(TABLES_WITH_CSV),
    conda:
        CONDA_ENV
    params:
        **output_params("tab"),
    shell:
        "flowmo {params.call} --out tex={output.tex} --out csv={output.csv} --out md={output.md} > {log} 2>&1"


# A table whose CSV is its input rather than its output (the parameter counts, which count_params writes).
rule table_of_csv:
    input:
        unpack(output_inputs("tab")),
        module=output_module("tab"),
    output:
        tex="results/tables/{table}.tex",
        md=report("results/tables/{table}.md", caption="../report/caption.rst", category="Tables"),
    log:
        "results/logs/figures/tab_{table}.log",
    benchmark:
        "results/benchmarks/figures/tab_{table}.tsv"
    wildcard_constraints:
        table="|".join(sorted(set(TABLE_NAMES) - set(TABLES_WITH_CSV))),
    conda:
        CONDA_ENV
    params:
        **output_params("tab"),
    shell:
        "flowmo {params.call} --out tex={output.tex} --out md={output.md} > {log} 2>&1"
