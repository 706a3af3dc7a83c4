# World models: one training job per model and training seed, and the parameter table
# (paper: FlowMo-WM Architecture; Training and Evaluation).


rule train:
    input:
        data="results/data/train",
    output:
        model="{seed_dir}/models/{model}.pt",
        metrics="{seed_dir}/models/{model}.metrics.csv",
    log:
        "{seed_dir}/logs/train/{model}.log",
    benchmark:
        "{seed_dir}/benchmarks/train/{model}.tsv"
    priority: 10
    conda:
        CONDA_ENV
    # One torch thread each, so on 2 cores two trainings run side by side: measured on a 2-core machine, a
    # second thread speeds one training's step up 1.3-1.5x, and two 1-thread trainings at once each run at
    # about their 1-thread speed (paper/PROTOCOL.md, section 21). Never two 2-thread torch processes at once.
    # The trainings go before the other jobs (priority, above): the run's critical path is PlaNet/RSSM's training.
    threads: 1
    # One GPU: a profile that gives `--resources gpu=N` (profiles/gpu) runs at most N of the torch-on-device jobs
    # (training, evaluation, ablation, probes, learned cells) at once; without it, the resource bounds nothing.
    resources:
        gpu=1,
    params:
        cfg=job("train"),
        train_seed=train_seed,
    shell:
        "flowmo train --model {wildcards.model} --train-seed {params.train_seed} --in data={input.data} "
        "--out model_file={output.model} --out metrics={output.metrics} "
        "--out checkpoints={wildcards.seed_dir}/checkpoints --threads {threads} > {log} 2>&1"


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
