# Prediction evaluation, context ablation and frozen probes
# (paper: Training and Evaluation; Results: prediction, ablations, representation analysis).


for _model in MODELS:

    rule:
        name:
            f"evaluate_{_model}"
        input:
            model=f"results/models/{_model}.pt",
            data="results/data/test",
        output:
            f"results/eval/prediction/{_model}.csv",
        log:
            f"results/logs/evaluate/{_model}.log",
        benchmark:
            f"results/benchmarks/evaluate/{_model}.tsv"
        conda:
            CONDA_ENV
        threads: 2
        params:
            model=_model,
            cfg=eval_config_json(_model),
        shell:
            "flowmo evaluate --model {params.model} --checkpoint {input.model} --data {input.data} "
            "--out {output} --threads {threads} --config-json {params.cfg:q} > {log} 2>&1"


rule gather_prediction:
    input:
        expand("results/eval/prediction/{model}.csv", model=MODELS),
    output:
        table="results/eval/prediction.csv",
        summary="results/eval/prediction_summary.csv",
    log:
        "results/logs/gather_prediction.log",
    benchmark:
        "results/benchmarks/gather_prediction.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo gather-prediction {input} --out {output.table} --summary {output.summary} > {log} 2>&1"


rule ablation:
    input:
        model="results/models/flowmo.pt",
        data="results/data/test",
    output:
        "results/eval/ablation.csv",
    log:
        "results/logs/ablation.log",
    benchmark:
        "results/benchmarks/ablation.tsv"
    conda:
        CONDA_ENV
    threads: 2
    params:
        cfg=eval_config_json("flowmo"),
    shell:
        "flowmo ablation --checkpoint {input.model} --data {input.data} --out {output} "
        "--threads {threads} --config-json {params.cfg:q} > {log} 2>&1"


rule probes:
    input:
        models=expand("results/models/{model}.pt", model=MODELS),
        data="results/data/test",
    output:
        "results/eval/probes.csv",
    log:
        "results/logs/probes.log",
    benchmark:
        "results/benchmarks/probes.tsv"
    conda:
        CONDA_ENV
    threads: 2
    params:
        names=" ".join(MODELS),
        cfg=config_json("seed", "render", "windows", "models", "train", "eval"),
    shell:
        "flowmo probes --models {params.names} --checkpoints {input.models} --data {input.data} "
        "--out {output} --threads {threads} --config-json {params.cfg:q} > {log} 2>&1"
