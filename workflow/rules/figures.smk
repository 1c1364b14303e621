# The figures of one case, drawn from the summary (mpsflow.plots).


rule figures:
    input:
        "results/summary.nc",
    output:
        **{
            name: report(
                f"results/figures/{{case}}_{name}.png",
                caption=f"../report/{name}.rst",
                category="Figures",
                subcategory="{case}",
            )
            for name in FIGURES
        },
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/figures/{case}.log",
    benchmark:
        "benchmarks/out/figures/{case}.tsv"
    script:
        "../scripts/figures.py"
