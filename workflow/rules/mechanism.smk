# The damping mechanism in numbers (mpsflow.mechanism): the washboard force of each gradient
# model on sliding rows, the one-layer sliding model, the Laplacians on a sliding lattice.


rule mechanism:
    output:
        report(
            [f"results/tables/mechanism_{name}.csv" for name in MECHANISM_TABLES],
            caption="../report/mechanism.rst",
            category="Tables",
        ),
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/tables/mechanism.log",
    benchmark:
        "benchmarks/out/tables/mechanism.tsv"
    params:
        outdir=lambda w, output: os.path.dirname(output[0]),
    script:
        "../scripts/mechanism.py"
