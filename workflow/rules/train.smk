# World models: one training rule per model, and the parameter table
# (paper: FlowMo-WM Architecture; Training and Evaluation).


for _model in MODELS:

    rule:
        name:
            f"train_{_model}"
        input:
            data="results/data/train",
        output:
            model=f"results/models/{_model}.pt",
            metrics=f"results/models/{_model}.metrics.csv",
        log:
            f"results/logs/train/{_model}.log",
        benchmark:
            f"results/benchmarks/train/{_model}.tsv"
        conda:
            CONDA_ENV
        threads: 2
        params:
            model=_model,
            cfg=train_config_json(_model),
        shell:
            "flowmo train --model {params.model} --data {input.data} --out {output.model} "
            "--metrics {output.metrics} --checkpoints results/checkpoints --threads {threads} "
            "--config-json {params.cfg:q} > {log} 2>&1"


rule count_params:
    output:
        "results/tables/params.csv",
    log:
        "results/logs/count_params.log",
    benchmark:
        "results/benchmarks/count_params.tsv"
    conda:
        CONDA_ENV
    params:
        cfg=config_json("models"),
    shell:
        "flowmo params --out {output} --config-json {params.cfg:q} > {log} 2>&1"
