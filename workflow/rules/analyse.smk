# Per-run comparison with the series solution (mpsflow.analysis.analyse_run).


rule analyse:
    input:
        "results/runs/{case}/angle{angle}/dx{spacing}.nc",
    output:
        "results/analysis/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/analyse/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/analyse/{case}/angle{angle}/dx{spacing}.tsv"
    params:
        analysis=analysis_params(),
    script:
        "../scripts/analyse.py"
