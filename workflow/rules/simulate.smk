# One MPS simulation per (case, angle, spacing): calls the package CLI, nothing else.
# Its params are only this run's options, so editing one spacing or angle reruns only its jobs.


rule simulate:
    output:
        "results/runs/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/simulate/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/simulate/{case}/angle{angle}/dx{spacing}.tsv"
    threads: config["threads"]
    priority: simulate_priority
    params:
        **simulate_params(),
    shell:
        SIMULATE_SHELL
