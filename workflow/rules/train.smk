# World models: one training job per model, and the parameter table
# (paper: FlowMo-WM Architecture; Training and Evaluation).


rule train:
    input:
        data="results/data/train",
    output:
        model="results/models/{model}.pt",
        metrics="results/models/{model}.metrics.csv",
    log:
        "results/logs/train/{model}.log",
    benchmark:
        "results/benchmarks/train/{model}.tsv"
    conda:
        CONDA_ENV
    threads: 2
    params:
        cfg=job("train"),
    shell:
        "flowmo train --model {wildcards.model} --in data={input.data} --out model_file={output.model} "
        "--out metrics={output.metrics} --out checkpoints=results/checkpoints --threads {threads} "
        "> {log} 2>&1"


rule count_params:
    output:
        "results/tables/params.csv",
    log:
        "results/logs/count_params.log",
    benchmark:
        "results/benchmarks/count_params.tsv"
    conda:
        CONDA_ENV
    threads: 1
    params:
        cfg=job("count_params"),
    shell:
        "flowmo count-params --out table={output} --threads {threads} > {log} 2>&1"
