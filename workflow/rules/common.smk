# Helpers shared by the rules: the config check, the simulate command, paths, per-run params.
# The study plan (which runs, their options, the cross-checks) is mpsflow.study.
import json
import os
import shlex

import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from mpsflow import cases, study
from mpsflow.mechanism import TABLES as MECHANISM_TABLES
from mpsflow.scheme import PRESETS, Scheme
from mpsflow.plots import FIGURES
from mpsflow.study import fmt
from mpsflow.tables import ABLATION_TABLE_VARS, TABLE_FILES

SCHEMA = "../schemas/config.schema.yaml"


wildcard_constraints:
    case="|".join(cases.names()),
    angle=r"[0-9]+(\.[0-9]+)?",
    spacing=r"[0-9]+(\.[0-9]+)?(e-?[0-9]+)?",
    variant=r"[A-Za-z0-9_]+",
    ngs=r"[0-9]+(\.[0-9]+)?",
    dt=r"[0-9]+(\.[0-9]+)?(e-?[0-9]+)?",
    seed=r"[0-9]+",
    L=r"[0-9]+(\.[0-9]+)?(e-?[0-9]+)?",
    preset="|".join(PRESETS),


def check_config(cfg):
    """Validate the whole configuration before any job; raise WorkflowError naming the key."""
    with open(workflow.source_path(SCHEMA)) as fh:
        errors = study.schema_errors(cfg, yaml.safe_load(fh))
    if errors:
        raise WorkflowError("invalid configuration:\n  " + "\n  ".join(errors))
    validate(cfg, SCHEMA)  # sets the schema defaults
    problems = study.config_problems(cfg)
    if problems:
        raise WorkflowError("invalid configuration:\n  " + "\n  ".join(problems))


check_config(config)


def config_sections(*sections):
    """JSON of the named top-level config sections: the provenance a collector records and
    the params Snakemake compares, so a change elsewhere in the config (another study's
    section, ``threads``) does not rerun it."""
    return json.dumps({k: config[k] for k in sections if k in config}, sort_keys=True)


# what every run and its analysis read; the main study adds its own grid of cases, the ablation
# and ensemble collectors their section
RUN_SECTIONS = ("physics", "timing", "scheme", "analysis")
STUDY_SECTIONS = ("cases", "angles", "spacings") + RUN_SECTIONS

# ---- the one simulate command of every simulate rule ------------------------------------------
# (--resume: a job killed before it wrote its run file continues from its newest checkpoint)
SIMULATE_SHELL = (
    "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
    "mpsflow simulate --case {wildcards.case} --angle {wildcards.angle} "
    "--spacing {wildcards.spacing} --t-end {params.t_end} "
    "--output-interval {params.output_interval} {params.sets} {params.extra}"
    "--checkpoint-every-s {params.checkpoint_every_s} --resume "
    "--threads {threads} --out {output} > {log} 2>&1"
)


def simulate_params(timing_block=None, scheme=None, run_extra=None, extra=None, timing=None):
    """The params of a simulate rule: its case's (merged) timing and the ``--set`` options.
    ``scheme(w)`` gives the Scheme options, ``run_extra(w)`` RunParams options over physics,
    ``extra(w)`` more flags of ``mpsflow simulate``; ``timing`` (t_end, output_interval) replaces
    the case's timing."""

    def sets(w):
        opts = {k: config["physics"][k] for k in study.PHYSICS_KEYS}
        opts.update(run_extra(w) if run_extra else {})
        opts.update(scheme(w) if scheme else config["scheme"])
        return " ".join(f"--set {shlex.quote(f'{k}={v}')}" for k, v in sorted(opts.items()))

    def tm(w, key):
        return (timing or study.merged_timing(config, w.case, timing_block))[key]

    return dict(t_end=lambda w: tm(w, "t_end"),
                output_interval=lambda w: tm(w, "output_interval"), sets=sets,
                extra=lambda w: f"{extra(w)} " if extra else "",
                checkpoint_every_s=config["checkpoint_every_s"])


def variant_scheme(block="ablation", extra=None):
    """Scheme options of a run of ``{block}.variants[{variant}]`` (``extra(w)`` on top)."""
    return lambda w: study.scheme_options(config, w.variant, block, extra(w) if extra else None)


def simulate_priority(wildcards):
    """Expensive runs first (``study.run_cost``: particle-steps and the inclination), so that
    on a few cores the sweep does not end with one long run alone."""
    t_end = config["timing"][wildcards.case]["t_end"]
    return int(round(10.0 * study.run_cost(wildcards.case, wildcards.angle, wildcards.spacing,
                                           t_end)))


def analysis_params(timing_block=None, labels=None):
    """The analyse rules' params: ``analysis.analyse_run`` keyword arguments of the job's case
    (``labels(w)``: extra coordinates such as the variant)."""
    return lambda w: study.analysis_params(config, w.case, timing_block,
                                           labels(w) if labels else None)


# ---- paths and targets ----------------------------------------------------------------------
def run_path(kind, case, angle, spacing):
    return f"results/{kind}/{case}/angle{fmt(angle)}/dx{fmt(spacing)}.nc"


def ablation_path(kind, variant, ngs, case, angle, spacing):
    return (f"results/ablation/{kind}/{variant}/ngs{fmt(ngs)}/{case}/angle{fmt(angle)}/"
            f"dx{fmt(spacing)}.nc")


def all_analyses(wildcards=None):
    return [run_path("analysis", c, a, s) for c, a, s in study.main_runs(config)]


def figure_paths(cfg):
    return [f"results/figures/{c}_{n}.png" for c in cfg["cases"] for n in FIGURES]


TABLES = [f"results/tables/{v}.csv" for v in TABLE_FILES]
MECHANISM_FILES = [f"results/tables/mechanism_{name}.csv" for name in MECHANISM_TABLES]
ABLATION_TABLES = tuple(ABLATION_TABLE_VARS) + ("convergence_order",)


def all_targets():
    return (["results/summary.nc", "results/tables/claims.csv"] + TABLES + MECHANISM_FILES
            + figure_paths(config))


# ---- ablation ----------------------------------------------------------------------------------
ABLATION_FIGURES = ("normal_gravity", "convergence")  # results/figures/ablation_{case}_{name}.png


def ablation_analyses(wildcards=None):
    return [ablation_path("analysis", *r) for r in study.ablation_runs(config)]


def ablation_outputs():
    """Every file of the `ablation` target (nothing when ablation.variants is empty)."""
    ab = config["ablation"]
    if not ab["variants"]:
        return []
    out = ["results/ablation.nc"]
    out += [f"results/tables/ablation_{v}.csv" for v in ABLATION_TABLES]
    out += [f"results/figures/ablation_{c}_{n}.png" for c in ab["cases"] for n in ABLATION_FIGURES]
    return out + ablation_dt_outputs()


def ablation_dt_outputs():
    """Every file of the dt study (target `ablation_dt`, also part of `ablation`)."""
    if not (config["ablation"]["variants"] and config["ablation"]["dt_study"]["variants"]):
        return []
    return (["results/ablation_dt.nc", "results/figures/ablation_dt_convergence.png"]
            + [f"results/tables/ablation_dt_{v}.csv" for v in ABLATION_TABLES])


def dt_run_input(w):
    """The run of one dt-study point: the main ablation's run file when that run exists in the
    ablation grid with the same effective dt_max (no duplicate simulation), else its own."""
    ab, d = config["ablation"], config["ablation"]["dt_study"]
    ngs = float(d["normal_gravity_scale"])
    own_dt = Scheme.from_dict(study.scheme_options(config, w.variant)).dt_max
    in_grid = (any(abs(float(g) - ngs) < 1e-12 for g in ab["normal_gravity_scales"])
               and w.case in ab["cases"]
               and any(fmt(a) == w.angle for a in ab["angles"])
               and any(fmt(s) == w.spacing for s in ab["spacings"]))
    if in_grid and abs(own_dt - float(w.dt)) <= 1e-12 * own_dt:
        return ablation_path("runs", w.variant, ngs, w.case, w.angle, w.spacing)
    return f"results/ablation_dt/runs/{w.variant}/dt{w.dt}/{w.case}/angle{w.angle}/dx{w.spacing}.nc"


def dt_analyses(wildcards=None):
    return [f"results/ablation_dt/analysis/{v}/dt{fmt(dt)}/{c}/angle{fmt(a)}/dx{fmt(s)}.nc"
            for v, dt, c, a, s in study.dt_study_runs(config)]


ABLATION_TIMING = config["ablation"]["timing"]


# ---- ensemble ----------------------------------------------------------------------------------
ENSEMBLE_TIMING = config["ensemble"]["timing"]


def ensemble_path(kind, variant, case, angle, spacing, seed):
    return (f"results/ensemble/{kind}/{variant}/{case}/angle{fmt(angle)}/dx{fmt(spacing)}/"
            f"seed{int(seed)}.nc")


def ensemble_analyses(wildcards=None):
    return [ensemble_path("analysis", *r) for r in study.ensemble_runs(config)]


def ensemble_outputs():
    """Every file of the `ensemble` target (nothing when ensemble.variants is empty)."""
    if not config["ensemble"]["variants"]:
        return []
    return ["results/ensemble.nc", "results/tables/ensemble.csv",
            "results/figures/ensemble_delta_nu.png", "results/figures/ensemble_error.png"]


# ---- collect -----------------------------------------------------------------------------------
def normal_gravity_analyses(variant):
    """The ablation analyses behind the normal-gravity claims of ``variant`` (none when the
    ablation has no such variant)."""
    if variant not in config["ablation"]["variants"]:
        return []
    return [ablation_path("analysis", variant, *r[1:])
            for r in study.normal_gravity_runs(config)]


def normal_gravity_input(variant):
    """The claims rule's normal-gravity collection, or nothing without its runs."""
    return (
        {"normal_gravity": f"results/normal_gravity/{variant}.nc"}
        if normal_gravity_analyses(variant)
        else {}
    )


# ---- schemes -----------------------------------------------------------------------------------
def scheme_analyses(wildcards):
    return [run_path(f"schemes/{v}/analysis", c, a, s)
            for v, c, a, s in study.scheme_study_runs(config) if v == wildcards.variant]


def scheme_outputs():
    out = []
    for v in config["scheme_studies"]:
        out.append(f"results/schemes/{v}/summary.nc")
        out += [f"results/tables/schemes/{v}/{t}.csv" for t in TABLE_FILES + ("claims",)]
    return out


# ---- L_study -----------------------------------------------------------------------------------
def L_analyses(wildcards=None):
    return [f"results/L_study/analysis/{v}/L{fmt(L)}/{c}/angle{fmt(a)}/dx{fmt(s)}.nc"
            for v, L, c, a, s in study.L_study_runs(config)]


def L_outputs():
    if not config["L_study"]["variants"]:
        return []
    return ["results/L_study.nc"] + [f"results/tables/L_study_{v}.csv" for v in ABLATION_TABLES]


# ---- reference ---------------------------------------------------------------------------------
def reference_tables():
    """{path relative to results/tables: file} of every table the configuration makes."""
    files = TABLES + MECHANISM_FILES + ["results/tables/claims.csv"]
    files += [p for p in ablation_outputs() if p.startswith("results/tables/")]
    files += [p for p in ensemble_outputs() if p.startswith("results/tables/")]
    files += [p for p in scheme_outputs() if p.startswith("results/tables/")]
    files += [p for p in L_outputs() if p.startswith("results/tables/")]
    files += [p for p in particles_outputs() if p.startswith("results/tables/")]
    if config["validation"]["cases"]:
        files += [p for p in validation_outputs() if p.startswith("results/tables/")]
    return {os.path.relpath(p, "results/tables"): p for p in files}


def reference_summaries():
    out = {"main": "results/summary.nc"}
    for name, path in (("ablation", "results/ablation.nc"), ("ablation_dt", "results/ablation_dt.nc"),
                       ("ensemble", "results/ensemble.nc"), ("L_study", "results/L_study.nc")):
        if path in ablation_outputs() + ensemble_outputs() + L_outputs():
            out[name] = path
    out.update({f"schemes/{v}": f"results/schemes/{v}/summary.nc" for v in config["scheme_studies"]})
    if config["validation"]["cases"]:
        out["validation"] = "results/validation.nc"
    return out


# ---- particles -------------------------------------------------------------------------------
PARTICLE_FIGURES = ("pressure_deviation", "velocity_ratio", "row_force")


def particle_run_path(preset):
    p = config["particles"]
    return (f"results/particles/runs/{preset}/{p['case']}/angle{fmt(p['angle'])}/"
            f"dx{fmt(p['spacing'])}.nc")


def particles_outputs():
    return [f"results/figures/particles_{n}.png" for n in PARTICLE_FIGURES] + [
        "results/tables/particles_row_force.csv"
    ]


# ---- validation (the flows beyond the paper, validation.smk) ---------------------------------
VALIDATION_SHELL = (
    "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
    "mpsflow simulate --case {wildcards.case} --preset {wildcards.preset} "
    "--spacing {wildcards.spacing} --t-end {params.t_end} "
    "--output-interval {params.output_interval} {params.sets} {params.snapshots} "
    "--checkpoint-every-s {params.checkpoint_every_s} --resume "
    "--threads {threads} --out {output} > {log} 2>&1"
)


def validation_params(twin=False):
    """The params of a validation run: its case block's timing, and ``--set`` options of the
    physics, the case's own parameters and ``scheme`` (over the preset); with ``twin``, those
    of its twin ``{k}`` on top (``validation.{case}.twins``)."""

    def opts(w):
        return study.validation_options(config, w.case, w.spacing)

    def sets(w):
        o = opts(w)
        pairs = {k: o[k] for k in study.PHYSICS_KEYS if k in o}
        pairs.update(o.get("case_options", {}))
        pairs.update(config["scheme"])
        pairs.update((config["validation"].get(w.case) or {}).get("scheme", {}))
        if twin:
            pairs.update(study.validation_twins(config, w.case)[int(w.k)])
        return " ".join(f"--set {shlex.quote(f'{k}={v}')}" for k, v in sorted(pairs.items()))

    def snapshots(w):
        dt = study.validation_snapshot_interval(config, w.case)
        return "" if dt is None else f"--snapshot-interval {dt}"

    return dict(t_end=lambda w: opts(w)["t_end"],
                output_interval=lambda w: opts(w)["output_interval"], sets=sets,
                snapshots=snapshots, checkpoint_every_s=config["checkpoint_every_s"])


def validation_run_paths(wildcards=None):
    return [f"results/validation/runs/{p}/{c}/dx{fmt(s)}.nc"
            for c, p, s in study.validation_runs(config)]


def validation_twin_paths(wildcards=None):
    return [f"results/validation/twins/{p}/{c}/dx{fmt(s)}/twin{k}.nc"
            for c, p, s, k in study.validation_twin_runs(config)]


def validation_outputs():
    cs = config["validation"]["cases"]
    return (["results/validation.nc"] + [f"results/tables/validation_{c}.csv" for c in cs]
            + [f"results/figures/validation_{c}.png" for c in cs])
