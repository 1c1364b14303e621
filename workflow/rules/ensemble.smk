# Seeded-perturbation ensembles: is the sign of delta-nu beyond the noise?
# `snakemake -j2 ensemble` -> results/ensemble.nc (members + mean, std, min, max, verdict),
# results/tables/ensemble.csv, results/figures/ensemble_{delta_nu,error}.png.
# Every variant x case x angle x spacing x seed of the `ensemble` block, with the initial fluid
# lattice displaced by `perturbation` l0 (RunParams perturbation, seed).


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
        **simulate_params(
            ENSEMBLE_TIMING,
            variant_scheme("ensemble"),
            lambda w: {
                "perturbation": float(config["ensemble"]["perturbation"]),
                "seed": int(w.seed),
            },
        ),
    shell:
        SIMULATE_SHELL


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
        analysis=analysis_params(
            ENSEMBLE_TIMING, lambda w: {"variant": w.variant, "seed": int(w.seed)}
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
