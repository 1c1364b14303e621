# mpsflow study: Motezuki & Cheng, "An experiment on the numerical damping of the MPS method".
# Thin entry point; the workflow lives under workflow/ (see docs/pipeline.md).
from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


include: "workflow/rules/common.smk"


report: "workflow/report/workflow.rst"


rule all:
    input:
        all_targets(),
    default_target: True


include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/collect.smk"
include: "workflow/rules/mechanism.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/ablation.smk"
include: "workflow/rules/ensemble.smk"
include: "workflow/rules/schemes.smk"
include: "workflow/rules/L_study.smk"
include: "workflow/rules/reference.smk"
include: "workflow/rules/particles.smk"
include: "workflow/rules/validation.smk"
