# Prediction evaluation, context ablation and frozen probes
# (paper: Training and Evaluation; Results: prediction, ablations, representation analysis).


rule evaluate:
    input:
        model="results/models/{model}.pt",
        data="results/data/test",
    output:
        prediction="results/eval/prediction/{model}.csv",
        errors="results/eval/errors/{model}.npz",
    log:
        "results/logs/evaluate/{model}.log",
    benchmark:
        "results/benchmarks/evaluate/{model}.tsv"
    conda:
        CONDA_ENV
    threads: 2
    resources:
        gpu=1,
    params:
        cfg=job("evaluate"),
    shell:
        "flowmo evaluate --model {wildcards.model} --in model_file={input.model} --in data={input.data} "
        "--out prediction={output.prediction} --out errors={output.errors} --threads {threads} > {log} 2>&1"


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
        "flowmo gather-prediction {input} --out table={output.table} --out summary={output.summary} > {log} 2>&1"


rule ablation:
    input:
        model="results/models/flowmo.pt",
        data="results/data/test",
    output:
        table="results/eval/ablation.csv",
        errors="results/eval/errors/ablation.npz",
    log:
        "results/logs/ablation.log",
    benchmark:
        "results/benchmarks/ablation.tsv"
    conda:
        CONDA_ENV
    threads: 2
    resources:
        gpu=1,
    params:
        cfg=job("ablation"),
    shell:
        "flowmo ablation --in model_file={input.model} --in data={input.data} --out table={output.table} "
        "--out errors={output.errors} --threads {threads} > {log} 2>&1"


MODEL_FILES = {m: f"results/models/{m}.pt" for m in MODELS}


rule probes:
    input:
        **MODEL_FILES,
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
    resources:
        gpu=1,
    params:
        cfg=job("probes"),
        models=in_args(MODEL_FILES),
    shell:
        "flowmo probes {params.models} --in data={input.data} --out table={output} --threads {threads} " "> {log} 2>&1"
