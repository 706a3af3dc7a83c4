# Datasets: simulator state of every train and test episode (paper: Training and Evaluation), and of each split
# outside the training distribution (ood.splits; paper: Discussion).


rule generate_dataset:
    output:
        directory("results/data/{split}"),
    log:
        "results/logs/generate_dataset/{split}.log",
    benchmark:
        "results/benchmarks/generate_dataset/{split}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    params:
        cfg=job("generate_dataset"),
    shell:
        "flowmo generate-dataset --split {wildcards.split} --out dataset={output} --threads {threads} " "> {log} 2>&1"


rule generate_ood_dataset:
    output:
        directory("results/data/ood/{ood}"),
    log:
        "results/logs/generate_dataset/ood_{ood}.log",
    benchmark:
        "results/benchmarks/generate_dataset/ood_{ood}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    params:
        cfg=job("generate_ood_dataset"),
    shell:
        "flowmo generate-ood-dataset --ood {wildcards.ood} --out dataset={output} --threads {threads} > {log} 2>&1"
