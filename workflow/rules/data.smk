# Datasets: simulator state of every train and test episode (paper: Training and Evaluation).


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
