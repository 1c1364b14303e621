# The reference result set in git: `snakemake -j2 reference` copies every table of the main
# study, the ablation, the dt study, the ensembles, the scheme studies and the L study into
# docs/results/ with their commit, host and config (mpsflow.reference).  The docs quote it;
# `mpsflow compare-reference` checks a fresh sweep against it.


rule reference:
    input:
        tables=list(reference_tables().values()),
        summaries=list(reference_summaries().values()),
    output:
        "docs/results/README.md",
        "docs/results/manifest.json",
        [f"docs/results/tables/{rel}" for rel in reference_tables()],
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/reference.log",
    benchmark:
        "benchmarks/out/reference.tsv"
    params:
        tables=reference_tables(),
        summaries=reference_summaries(),
        config=lambda w: config_sections(*sorted(config)),
        outdir=lambda w, output: os.path.dirname(output[0]),
    script:
        "../scripts/reference.py"
