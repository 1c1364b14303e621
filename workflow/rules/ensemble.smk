# Seeded-perturbation ensembles (issue 6 item 3): is the sign of delta-nu beyond the noise?
# `snakemake -j2 ensemble` -> results/ensemble.nc (members + mean, std, min, max, verdict),
# results/tables/ensemble.csv, results/figures/ensemble_{delta_nu,error}.png.
# Every variant x case x angle x spacing x seed of the `ensemble` block, with the initial fluid
# lattice displaced by `perturbation` l0 (RunParams perturbation, seed).  Included by ablation.smk.


rule ensemble:
    input:
        ensemble_outputs(),


rule simulate_ensemble:
    output:
        "results/ensemble/runs/{variant}/{case}/angle{angle}/dx{spacing}/seed{seed}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ensemble/simulate/{variant}/{case}/angle{angle}/dx{spacing}/seed{seed}.log",
    benchmark:
        "benchmarks/out/ensemble/simulate/{variant}/{case}/angle{angle}/dx{spacing}/seed{seed}.tsv"
    threads: config["threads"]
    priority: simulate_priority
    params:
        t_end=lambda w: ensemble_timing(w.case)["t_end"],
        output_interval=lambda w: ensemble_timing(w.case)["output_interval"],
        sets=lambda w: simulate_sets(
            w,
            scheme_extra=config["ensemble"]["variants"][w.variant],
            run_extra={
                "perturbation": float(config["ensemble"]["perturbation"]),
                "seed": int(w.seed),
            },
        ),
        checkpoint_every_s=config["checkpoint_every_s"],
    shell:
        "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
        "mpsflow simulate --case {wildcards.case} --angle {wildcards.angle} "
        "--spacing {wildcards.spacing} --t-end {params.t_end} "
        "--output-interval {params.output_interval} {params.sets} "
        "--checkpoint-every-s {params.checkpoint_every_s} --resume "
        "--threads {threads} --out {output} > {log} 2>&1"


rule analyse_ensemble:
    input:
        "results/ensemble/runs/{variant}/{case}/angle{angle}/dx{spacing}/seed{seed}.nc",
    output:
        "results/ensemble/analysis/{variant}/{case}/angle{angle}/dx{spacing}/seed{seed}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ensemble/analyse/{variant}/{case}/angle{angle}/dx{spacing}/seed{seed}.log",
    benchmark:
        "benchmarks/out/ensemble/analyse/{variant}/{case}/angle{angle}/dx{spacing}/seed{seed}.tsv"
    params:
        analysis=lambda w: ablation_analysis_params(
            w, config["ensemble"]["timing"], {"variant": w.variant, "seed": int(w.seed)}
        ),
    script:
        "../scripts/analyse.py"


rule collect_ensemble:
    input:
        ensemble_analyses,
    output:
        "results/ensemble.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ensemble/collect.log",
    benchmark:
        "benchmarks/out/ensemble/collect.tsv"
    params:
        config=lambda w: config_sections("ensemble", *RUN_SECTIONS),
        dims=["variant", "case", "angle", "spacing", "seed"],
        perturbation=lambda w: float(config["ensemble"]["perturbation"]),
    script:
        "../scripts/collect_ensemble.py"


rule ensemble_table:
    input:
        "results/ensemble.nc",
    output:
        "results/tables/ensemble.csv",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ensemble/table.log",
    benchmark:
        "benchmarks/out/ensemble/table.tsv"
    script:
        "../scripts/ensemble_outputs.py"


rule ensemble_figures:
    input:
        "results/ensemble.nc",
    output:
        delta_nu="results/figures/ensemble_delta_nu.png",
        error_pct="results/figures/ensemble_error.png",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ensemble/figures.log",
    benchmark:
        "benchmarks/out/ensemble/figures.tsv"
    script:
        "../scripts/ensemble_outputs.py"
