# The downstream planning grid (paper: "Vehicles and tasks", planning paragraph of "Training and
# Evaluation", "Planning results"): one job per (method, boat, task, flow family) cell, then the summary. A
# learned cell runs once per training seed (its {seed_dir}); a LOS cell, which no training touches, once.


# A learned cell: one job per cell (plan_cell_learned), or, with plan.group_flows, one job per (method, boat, task)
# that plans the cells of every family of plan.flows together in lock-step and writes each cell's own files
# (plan_cells_learned). One rule of either shape: the shapes differ in their job's unit, outputs and call only.
if config["plan"]["group_flows"]:
    LEARNED = dict(
        stage="plan_cells_learned",
        unit="{method}/{boat}/{task}",
        flows=config["plan"]["flows"],
        flow_arg="",
        outputs="--out cells={params.cells}",
        params=dict(cells="{seed_dir}/plan/{method}/{boat}/{task}"),
    )
else:
    LEARNED = dict(
        stage="plan_cell_learned",
        unit=PLAN_CELL,
        flows=["{flow}"],
        flow_arg=" --flow {wildcards.flow}",
        outputs="--out csv={output.csv} --out trajectories={output.trajectories}",
        params={},
    )


rule:
    name:
        LEARNED["stage"]
    input:
        model="{seed_dir}/models/{method}.pt",
    output:
        csv=expand("{{seed_dir}}/plan/{{method}}/{{boat}}/{{task}}/{flow}.csv", flow=LEARNED["flows"]),
        trajectories=expand(
            "{{seed_dir}}/plan/{{method}}/{{boat}}/{{task}}/{flow}.trajectories.npz", flow=LEARNED["flows"]
        ),
    log:
        f"{{seed_dir}}/logs/plan/{LEARNED['unit']}.log",
    benchmark:
        f"{{seed_dir}}/benchmarks/plan/{LEARNED['unit']}.tsv"
    wildcard_constraints:
        method="|".join(MODELS),
    conda:
        CONDA_ENV
    threads: 1
    resources:
        gpu=1,
    params:
        **LEARNED["params"],
        cfg=job(LEARNED["stage"]),
    shell:
        f"flowmo {LEARNED['stage'].replace('_', '-')} --method {{wildcards.method}} --boat {{wildcards.boat}} "
        f"--task {{wildcards.task}}{LEARNED['flow_arg']} --in model_file={{input.model}} {LEARNED['outputs']} "
        "--threads {threads} > {log} 2>&1"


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
        cfg=job("plan_cell_los"),
    shell:
        "flowmo plan-cell-los --method {wildcards.method} --boat {wildcards.boat} --task {wildcards.task} "
        "--flow {wildcards.flow} --out csv={output.csv} --out trajectories={output.trajectories} "
        "> {log} 2>&1"


# The planner's ceiling: the shared planner over the true simulator, a diagnostic beside the grid (not one of
# the paper's eight methods), on the first plan.ceiling.episodes of each cell's paired episodes.
rule plan_cell_ceiling:
    output:
        csv=f"results/plan/{PLAN_CELL}.csv",
        trajectories=f"results/plan/{PLAN_CELL}.trajectories.npz",
    log:
        f"results/logs/plan/{PLAN_CELL}.log",
    benchmark:
        f"results/benchmarks/plan/{PLAN_CELL}.tsv"
    wildcard_constraints:
        method="|".join(DIAGNOSTICS),
    conda:
        CONDA_ENV
    threads: 1
    params:
        cfg=job("plan_cell_ceiling"),
    shell:
        "flowmo plan-cell-ceiling --method {wildcards.method} --boat {wildcards.boat} --task {wildcards.task} "
        "--flow {wildcards.flow} --out csv={output.csv} --out trajectories={output.trajectories} "
        "> {log} 2>&1"


rule summarize_ceiling:
    input:
        plan_cells(f"results/plan/{PLAN_CELL}.csv", DIAGNOSTICS),
    output:
        summary="results/plan/ceiling_summary.csv",
        episodes="results/plan/ceiling_episodes.csv",
    log:
        "results/logs/plan/ceiling_summary.log",
    benchmark:
        "results/benchmarks/plan/ceiling_summary.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo summarize-ceiling {input} --out summary={output.summary} --out episodes={output.episodes} > {log} 2>&1"


# The planner's ladder: the ceiling degraded one way at a time (one job per rung and boat), each learned model's
# differential response on its own cells' states (one job per model and boat), and their table.
rule plan_ladder_rung:
    output:
        episodes="results/plan/ladder/{rung}/{boat}.csv",
        response="results/plan/ladder/{rung}/{boat}.response.csv",
    log:
        "results/logs/plan/ladder/{rung}/{boat}.log",
    benchmark:
        "results/benchmarks/plan/ladder/{rung}/{boat}.tsv"
    wildcard_constraints:
        rung="|".join(LADDER_RUNGS),
    conda:
        CONDA_ENV
    threads: 1
    params:
        cfg=job("plan_ladder_rung"),
    shell:
        "flowmo plan-ladder-rung --rung {wildcards.rung} --boat {wildcards.boat} --out episodes={output.episodes} "
        "--out response={output.response} > {log} 2>&1"


rule ladder_response:
    input:
        model="results/models/{method}.pt",
        cells=lambda wildcards: expand(
            "results/plan/{method}/{boat}/{task}/{flow}.trajectories.npz",
            method=wildcards.method,
            boat=wildcards.boat,
            task=config["plan"]["tasks"],
            flow=config["plan"]["flows"],
        ),
    output:
        "results/plan/ladder/response/{method}/{boat}.response.csv",
    log:
        "results/logs/plan/ladder/response/{method}/{boat}.log",
    benchmark:
        "results/benchmarks/plan/ladder/response/{method}/{boat}.tsv"
    wildcard_constraints:
        method="|".join(MODELS),
    conda:
        CONDA_ENV
    threads: 1
    params:
        cells="results/plan/{method}/{boat}",
        cfg=job("ladder_response"),
    shell:
        "flowmo ladder-response --method {wildcards.method} --boat {wildcards.boat} --in model_file={input.model} "
        "--in cells={params.cells} --out response={output} --threads {threads} > {log} 2>&1"


rule summarize_ladder:
    input:
        rungs=expand(
            "results/plan/ladder/{rung}/{boat}{ext}", rung=LADDER_RUNGS, boat=BOATS, ext=(".csv", ".response.csv")
        ),
        responses=expand("results/plan/ladder/response/{method}/{boat}.response.csv", method=MODELS, boat=BOATS),
        plan_summary="results/plan/summary.csv",
        ceiling_summary="results/plan/ceiling_summary.csv",
    output:
        "results/plan/ladder.csv",
    log:
        "results/logs/plan/ladder.log",
    benchmark:
        "results/benchmarks/plan/ladder.tsv"
    conda:
        CONDA_ENV
    params:
        cfg=job("summarize_ladder"),
    shell:
        "flowmo summarize-ladder {input.rungs} {input.responses} --in plan_summary={input.plan_summary} "
        "--in ceiling_summary={input.ceiling_summary} --out table={output} > {log} 2>&1"


rule summarize_plan:
    input:
        seed_cells,
    output:
        summary="{seed_dir}/plan/summary.csv",
        episodes="{seed_dir}/plan/episodes.csv",
    log:
        "{seed_dir}/logs/plan/summary.log",
    benchmark:
        "{seed_dir}/benchmarks/plan/summary.tsv"
    conda:
        CONDA_ENV
    shell:
        "flowmo summarize-plan {input} --out summary={output.summary} --out episodes={output.episodes} > {log} 2>&1"


# After the summary (its cross-check), not beside the cells: ready while the models train, a job with 320
# inputs made the scheduler re-read their sizes continuously, taking one of the two cores.
rule los_calibration:
    input:
        cells=plan_cells(f"results/plan/{PLAN_CELL}.csv", LOS_METHODS),
        summary="results/plan/summary.csv",
    output:
        "results/plan/los_calibration.csv",
    log:
        "results/logs/plan/los_calibration.log",
    benchmark:
        "results/benchmarks/plan/los_calibration.tsv"
    conda:
        CONDA_ENV
    params:
        cfg=job("los_calibration"),
    shell:
        "flowmo los-calibration {input.cells} --in summary={input.summary} --out calibration={output} > {log} 2>&1"


rule failure_by_strength:
    input:
        episodes="results/plan/episodes.csv",
        ceiling="results/plan/ceiling_episodes.csv",
    output:
        strengths="results/plan/flow_strength.csv",
        table="results/plan/failure_by_strength.csv",
    log:
        "results/logs/plan/failure_by_strength.log",
    benchmark:
        "results/benchmarks/plan/failure_by_strength.tsv"
    conda:
        CONDA_ENV
    params:
        cfg=job("failure_by_strength"),
    shell:
        "flowmo failure-by-strength --in episodes={input.episodes} --in ceiling={input.ceiling} "
        "--out strengths={output.strengths} "
        "--out table={output.table} > {log} 2>&1"
