# Prediction evaluation, context ablation and frozen probes
# (paper: Training and Evaluation; Results: prediction, ablations, representation analysis).


rule evaluate:
    input:
        model="{seed_dir}/models/{model}.pt",
        data="results/data/test",
    output:
        prediction="{seed_dir}/eval/prediction/{model}.csv",
        errors="{seed_dir}/eval/errors/{model}.npz",
    log:
        "{seed_dir}/logs/evaluate/{model}.log",
    benchmark:
        "{seed_dir}/benchmarks/evaluate/{model}.tsv"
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
        model="{seed_dir}/models/flowmo.pt",
        data="results/data/test",
    output:
        table="{seed_dir}/eval/ablation.csv",
        errors="{seed_dir}/eval/errors/ablation.npz",
    log:
        "{seed_dir}/logs/ablation.log",
    benchmark:
        "{seed_dir}/benchmarks/ablation.tsv"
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


# Seed 0's models (the tables' and the paper's); the probes take every seed's, keyed name or name/seed
# (flowmo.probes.seed_files), and as inputs name_seed<s>.
MODEL_FILES = {m: f"results/models/{m}.pt" for m in MODELS}
EXTRA_MODEL_FILES = {(m, s): f"{seed_dir(s)}/models/{m}.pt" for s in EXTRA_SEEDS for m in MODELS}
PROBE_MODELS = {**MODEL_FILES, **{f"{m}/{s}": path for (m, s), path in EXTRA_MODEL_FILES.items()}}


rule probes:
    input:
        **MODEL_FILES,
        **{f"{m}_seed{s}": path for (m, s), path in EXTRA_MODEL_FILES.items()},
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
        models=in_args(PROBE_MODELS),
    shell:
        "flowmo probes {params.models} --in data={input.data} --out table={output} --threads {threads} " "> {log} 2>&1"
