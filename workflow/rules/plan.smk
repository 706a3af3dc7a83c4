# The downstream planning grid (paper: "Vehicles and tasks", planning paragraph of "Training and
# Evaluation", "Planning results"): one job per (method, boat, task, flow family) cell, then the summary.


rule plan_cell_learned:
    input:
        model="results/models/{method}.pt",
    output:
        csv="results/plan/" + PLAN_CELL + ".csv",
        trajectories="results/plan/" + PLAN_CELL + ".trajectories.npz",
    params:
        cfg=lambda wc: plan_cell_json(wc.method),
    wildcard_constraints:
        method="|".join(MODELS),
    log:
        "results/logs/plan/" + PLAN_CELL + ".log",
    benchmark:
        "results/benchmarks/plan/" + PLAN_CELL + ".tsv"
    threads: 1
    shell:
        "flowmo plan-cell --method {wildcards.method} --boat {wildcards.boat} --task {wildcards.task} "
        "--flow {wildcards.flow} --checkpoint {input.model} --out {output.csv} "
        "--trajectories {output.trajectories} --threads {threads} --config-json {params.cfg:q} > {log} 2>&1"


rule plan_cell_los:
    output:
        csv="results/plan/" + PLAN_CELL + ".csv",
        trajectories="results/plan/" + PLAN_CELL + ".trajectories.npz",
    params:
        cfg=lambda wc: plan_cell_json(wc.method),
    wildcard_constraints:
        method="|".join(LOS_METHODS),
    log:
        "results/logs/plan/" + PLAN_CELL + ".log",
    benchmark:
        "results/benchmarks/plan/" + PLAN_CELL + ".tsv"
    threads: 1
    shell:
        "flowmo plan-cell --method {wildcards.method} --boat {wildcards.boat} --task {wildcards.task} "
        "--flow {wildcards.flow} --out {output.csv} --trajectories {output.trajectories} "
        "--config-json {params.cfg:q} > {log} 2>&1"


rule summarize_plan:
    input:
        plan_cells("results/plan/" + PLAN_CELL + ".csv"),
    output:
        "results/plan/summary.csv",
    log:
        "results/logs/plan/summary.log",
    benchmark:
        "results/benchmarks/plan/summary.tsv"
    shell:
        "flowmo summarize-plan {input} --out {output} > {log} 2>&1"
