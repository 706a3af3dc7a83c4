# World models: one training job per model and training seed, and the parameter table
# (paper: FlowMo-WM Architecture; Training and Evaluation).


# train.from (null: train): a reference folder whose models the training jobs install instead (flowmo.train.
# install_model), each checked against the sha256 its manifest records; everything after training runs as usual.
TRAIN_FROM = config["train"]["from"]

from flowmo.stages import training_priority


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
    priority: lambda wildcards: training_priority(wildcards.model)
    conda:
        CONDA_ENV
    # One torch thread each, so on 2 cores two trainings run side by side: measured on a 2-core machine, a
    # second thread speeds one training's step up 1.3-1.5x, and two 1-thread trainings at once each run at
    # about their 1-thread speed (paper/PROTOCOL.md, section 21). Never two 2-thread torch processes at once.
    # The trainings go before the other jobs, the longest first (priority, above: flowmo.stages.TRAINING_ORDER):
    # the run's critical path is PlaNet/RSSM's training.
    threads: 1
    # One GPU: a profile that gives `--resources gpu=N` (profiles/gpu) runs at most N of the torch-on-device jobs
    # (training, evaluation, ablation, probes, learned cells) at once; without it, the resource bounds nothing.
    resources:
        gpu=1,
    # train.from (config/from-reference.yaml): the reference whose models are installed in place of training
    params:
        **({"source": TRAIN_FROM} if TRAIN_FROM else {}),
        cfg=job("train"),
        train_seed=train_seed,
    shell:
        (
            "flowmo install-model --model {wildcards.model} --train-seed {params.train_seed} "
            "--in reference={params.source} --out model_file={output.model} --out metrics={output.metrics} "
            "> {log} 2>&1"
            if TRAIN_FROM
            else "flowmo train --model {wildcards.model} --train-seed {params.train_seed} --in data={input.data} "
            "--out model_file={output.model} --out metrics={output.metrics} "
            "--out checkpoints={wildcards.seed_dir}/checkpoints --threads {threads} > {log} 2>&1"
        )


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
