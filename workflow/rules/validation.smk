# The flows beyond the paper (docs/cases.md): `snakemake -j2 validation`.  Each flow of
# validation.cases at every preset x spacing, and once more per twin of its block (scheme
# options over the run's: the spread of its results); one collector writes
# results/validation.nc and a table and a figure per flow.  Not part of the default target.


rule validation_simulate:
    output:
        "results/validation/runs/{preset}/{case}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/validation/simulate/{preset}/{case}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/validation/{preset}/{case}/dx{spacing}.tsv"
    params:
        **validation_params(),
    threads: 1
    priority: 5
    shell:
        VALIDATION_SHELL


rule validation_twin_simulate:
    output:
        "results/validation/twins/{preset}/{case}/dx{spacing}/twin{k}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/validation/twins/{preset}/{case}/dx{spacing}/twin{k}.log",
    benchmark:
        "benchmarks/out/validation/twins/{preset}/{case}/dx{spacing}/twin{k}.tsv"
    params:
        **validation_params(twin=True),
    threads: 1
    priority: 5
    shell:
        VALIDATION_SHELL


rule validation_collect:
    input:
        runs=validation_run_paths(),
        twins=validation_twin_paths(),
    output:
        nc="results/validation.nc",
        tables=[f"results/tables/validation_{c}.csv" for c in config["validation"]["cases"]],
        figures=[f"results/figures/validation_{c}.png" for c in config["validation"]["cases"]],
    conda:
        "../envs/mpsflow.yaml"
    params:
        runs=[list(r) for r in study.validation_runs(config)],
        twins=[list(r) for r in study.validation_twin_runs(config)],
        config=config_sections("validation", "physics", "scheme"),
    log:
        "logs/validation/collect.log",
    script:
        "../scripts/validation.py"


rule validation:
    input:
        validation_outputs(),
