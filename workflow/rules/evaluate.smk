# Prediction evaluation, context ablation and frozen probes
# (paper: Training and Evaluation; Results: prediction, ablations, representation analysis), and the same models on
# flows outside the training distribution (paper: Discussion).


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


# Seed 0's models on each split outside the training distribution (ood.splits), and those splits against the test
# split (flowmo.ood).
rule evaluate_ood:
    input:
        **MODEL_FILES,
        data="results/data/ood/{ood}",
    output:
        prediction="results/eval/ood/{ood}/prediction.csv",
        errors="results/eval/ood/{ood}/errors.npz",
    log:
        "results/logs/evaluate_ood/{ood}.log",
    benchmark:
        "results/benchmarks/evaluate_ood/{ood}.tsv"
    conda:
        CONDA_ENV
    threads: 2
    resources:
        gpu=1,
    params:
        cfg=job("evaluate_ood"),
        models=in_args(MODEL_FILES),
    shell:
        "flowmo evaluate-ood --ood {wildcards.ood} {params.models} --in data={input.data} "
        "--out prediction={output.prediction} --out errors={output.errors} --threads {threads} > {log} 2>&1"


OOD_INPUTS = {
    **{m: f"results/eval/errors/{m}.npz" for m in MODELS},
    "ablation_errors": "results/eval/errors/ablation.npz",
    "test_data": "results/data/test",
    **{f"data_{n}": f"results/data/ood/{n}" for n in OOD_SPLITS},
    **{f"errors_{n}": f"results/eval/ood/{n}/errors.npz" for n in OOD_SPLITS},
}


rule summarize_ood:
    input:
        **OOD_INPUTS,
    output:
        summary="results/eval/ood_summary.csv",
        bins="results/eval/ood_bins.csv",
    log:
        "results/logs/summarize_ood.log",
    benchmark:
        "results/benchmarks/summarize_ood.tsv"
    conda:
        CONDA_ENV
    params:
        cfg=job("summarize_ood"),
        ins=in_args(OOD_INPUTS),
    shell:
        "flowmo summarize-ood {params.ins} --out summary={output.summary} --out bins={output.bins} > {log} 2>&1"


# Only the evaluation outside the training distribution and what it needs (config/holdout.yaml's target).
rule ood:
    input:
        "results/eval/ood_summary.csv",
        expand("figures/ood_strength.{ext}", ext=("pdf", "png")),
