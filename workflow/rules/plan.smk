# The downstream planning grid (paper: "Vehicles and tasks", planning paragraph of "Training and
# Evaluation", "Planning results"): one job per (method, boat, task, flow family) cell, then the summary.


rule plan_cell_learned:
    input:
        model="results/models/{method}.pt",
    output:
        csv=f"results/plan/{PLAN_CELL}.csv",
        trajectories=f"results/plan/{PLAN_CELL}.trajectories.npz",
    log:
        f"results/logs/plan/{PLAN_CELL}.log",
    benchmark:
        f"results/benchmarks/plan/{PLAN_CELL}.tsv"
    wildcard_constraints:
        method="|".join(MODELS),
    conda:
        CONDA_ENV
    threads: 1
    params:
        cfg=lambda wc: plan_cell_json(wc.method),
    shell:
        "flowmo plan-cell --method {wildcards.method} --boat {wildcards.boat} --task {wildcards.task} "
        "--flow {wildcards.flow} --checkpoint {input.model} --out {output.csv} "
        "--trajectories {output.trajectories} --threads {threads} --config-json {params.cfg:q} > {log} 2>&1"


rule plan_cell_los:
    output:
        csv=f"results/plan/{PLAN_CELL}.csv",
        trajectories=f"results/plan/{PLAN_CELL}.trajectories.npz",
    log:
        f"results/logs/plan/{PLAN_CELL}.log",
    benchmark:
        f"results/benchmarks/plan/{PLAN_CELL}.tsv"
    wildcard_constraints:
        method="|".join(LOS_METHODS),
    conda:
        CONDA_ENV
    threads: 1
    params:
        cfg=lambda wc: plan_cell_json(wc.method),
    shell:
        "flowmo plan-cell --method {wildcards.method} --boat {wildcards.boat} --task {wildcards.task} "
        "--flow {wildcards.flow} --out {output.csv} --trajectories {output.trajectories} "
        "--config-json {params.cfg:q} > {log} 2>&1"


rule summarize_plan:
    input:
        plan_cells(f"results/plan/{PLAN_CELL}.csv"),
    output:
        "results/plan/summary.csv",
    log:
        "results/logs/plan/summary.log",
    benchmark:
        "results/benchmarks/plan/summary.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo summarize-plan {input} --out {output} > {log} 2>&1"
