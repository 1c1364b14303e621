# Stack the per-run analyses into results/summary.nc, write the tables, decide the claims.


rule collect:
    input:
        all_analyses,
    output:
        "results/summary.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/collect/summary.log",
    benchmark:
        "benchmarks/out/collect/summary.tsv"
    params:
        config=lambda w: config_sections(*STUDY_SECTIONS),
    script:
        "../scripts/collect.py"


rule tables:
    input:
        "results/summary.nc",
    output:
        report(
            TABLES,
            caption="../report/tables.rst",
            category="Tables",
        ),
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/tables/tables.log",
    benchmark:
        "benchmarks/out/tables/tables.tsv"
    params:
        outdir=lambda w, output: os.path.dirname(output[0]),
    script:
        "../scripts/tables.py"


rule collect_normal_gravity:
    input:
        lambda w: normal_gravity_analyses(w.variant),
    output:
        "results/normal_gravity/{variant}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/collect/normal_gravity_{variant}.log",
    benchmark:
        "benchmarks/out/collect/normal_gravity_{variant}.tsv"
    params:
        config=lambda w: config_sections("ablation", "claims", *RUN_SECTIONS),
        dims=["normal_gravity_scale", "case", "angle", "spacing"],
    script:
        "../scripts/collect.py"


rule claims:
    input:
        summary="results/summary.nc",
        **normal_gravity_input(config["claims"]["normal_gravity"]["variant"]),
    output:
        report(
            "results/tables/claims.csv",
            caption="../report/claims.rst",
            category="Tables",
        ),
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/tables/claims.log",
    benchmark:
        "benchmarks/out/tables/claims.tsv"
    script:
        "../scripts/claims.py"
