# Stack the per-run analyses into results/summary.nc and write the tables.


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
