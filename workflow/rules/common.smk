# Helpers shared by the rules: configuration checks, path builders, per-run parameters.
import json
import os
import shlex

import jsonschema
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from mpsflow.plots import FIGURES
from mpsflow.scheme import ConfigError, RunParams, Scheme, check_compatible

SCHEMA = "../schemas/config.schema.yaml"
CASES = ("poiseuille", "falling_film")
PHYSICS_KEYS = ("nu", "rho", "g", "L", "periodic_length", "normal_gravity_scale")


wildcard_constraints:
    case="poiseuille|falling_film",
    angle=r"[0-9]+(\.[0-9]+)?",
    spacing=r"[0-9]+(\.[0-9]+)?(e-?[0-9]+)?",
    variant=r"[A-Za-z0-9_]+",
    ngs=r"[0-9]+(\.[0-9]+)?",


def config_sections(*sections):
    """JSON of the named top-level config sections: the provenance a collector records and
    the params Snakemake compares, so a change elsewhere in the config (another study's
    section, ``threads``) does not rerun it."""
    return json.dumps({k: config[k] for k in sections if k in config}, sort_keys=True)


# what every run and its analysis read; the main study adds its own grid of cases, the ablation
# and ensemble collectors their section
RUN_SECTIONS = ("physics", "timing", "scheme", "analysis")
STUDY_SECTIONS = ("cases", "angles", "spacings") + RUN_SECTIONS


def fmt(x):
    """How numbers appear in paths: 2, 7.5, 0.0002 (``f"{x:g}"``)."""
    return f"{float(x):g}"


def _schema_errors(cfg):
    """Every schema violation, each naming its config key (checked before defaults are set)."""
    with open(workflow.source_path(SCHEMA)) as fh:
        schema = yaml.safe_load(fh)
    validator = jsonschema.Draft202012Validator(schema)
    out = []
    for err in sorted(validator.iter_errors(cfg), key=lambda e: [str(p) for p in e.absolute_path]):
        key = ".".join(str(p) for p in err.absolute_path) or "<top level>"
        allowed = ""
        if err.validator == "enum":
            allowed = f" (allowed: {err.validator_value})"
        out.append(f"config key '{key}': {err.message}{allowed}")
    return out


def check_config(cfg):
    """Validate the whole configuration before any job; raise WorkflowError naming the key."""
    errors = _schema_errors(cfg)
    if errors:
        raise WorkflowError("invalid configuration:\n  " + "\n  ".join(errors))
    validate(cfg, SCHEMA)  # sets the schema defaults
    problems = []
    try:
        Scheme.from_dict(cfg["scheme"])
    except ConfigError as err:
        problems.append(f"config key 'scheme': {err}")
    for name, opts in cfg["ablation"]["variants"].items():
        try:
            Scheme.from_dict({**cfg["scheme"], **opts})
        except ConfigError as err:
            problems.append(f"config key 'ablation.variants.{name}': {err}")
    for case in dict.fromkeys(cfg["cases"] + (cfg["ablation"]["cases"] if cfg["ablation"]["variants"] else [])):
        tm = cfg["timing"][case]
        te, tc, w, dt = tm["t_end"], tm["t_compare"], tm["mean_window"], tm["output_interval"]
        key = f"timing.{case}"
        if tc > te * (1 + 1e-12):
            problems.append(f"config key '{key}.t_compare': {tc} is past t_end={te}")
        for nm, val in (("t_compare", tc), ("t_end", te)):
            ratio = val / dt
            if abs(ratio - round(ratio)) > 1e-6 * max(ratio, 1.0):
                problems.append(
                    f"config key '{key}.{nm}': {val} is not a multiple of output_interval={dt}"
                )
        if w > tc * (1 + 1e-12):
            problems.append(f"config key '{key}.mean_window': {w} is longer than t_compare={tc}")
    lo, hi = cfg["analysis"]["delta_nu_bounds"]
    if not lo < 1 < hi:
        problems.append(
            f"config key 'analysis.delta_nu_bounds': [{lo}, {hi}] must satisfy lo < 1 < hi"
        )
    runs = all_runs(cfg) + [
        (c, a, s, {"normal_gravity_scale": g}) for _, g, c, a, s in ablation_runs(cfg)
    ]
    for case, angle, spacing, extra in runs:
        try:
            params = RunParams.from_dict(run_options(cfg, case, angle, spacing, extra))
            check_compatible(params, Scheme.from_dict(cfg["scheme"]))
        except ConfigError as err:
            problems.append(f"config key{_run_error_key(err, case)}: {err}")
    if problems:
        raise WorkflowError("invalid configuration:\n  " + "\n  ".join(dict.fromkeys(problems)))


def _run_error_key(err, case):
    """Where in config.yaml the option a run's RunParams / check_compatible error names
    (``ConfigError.key``) comes from: " 'timing.poiseuille.t_end'", ...; the sections that make
    up a run where it names none of them."""
    where = {"t_end": f"timing.{case}.t_end", "output_interval": f"timing.{case}.output_interval",
             "spacing": "spacings", "angle": "angles"}
    where.update({k: f"physics.{k}" for k in PHYSICS_KEYS})
    if err.key in where:
        return f" '{where[err.key]}'"
    return "s spacings / angles / physics / scheme"


def all_runs(cfg):
    """(case, angle, spacing, extra-options) of every run of the main study."""
    return [(c, a, s, {}) for c in cfg["cases"] for a in cfg["angles"] for s in cfg["spacings"]]


def run_options(cfg, case, angle, spacing, extra=None):
    """The RunParams + Scheme options of one run: only what that run depends on."""
    tm = cfg["timing"][case]
    opts = {k: cfg["physics"][k] for k in PHYSICS_KEYS}
    opts.update(case=case, angle=float(angle), spacing=float(spacing),
                t_end=tm["t_end"], output_interval=tm["output_interval"])
    opts.update(extra or {})
    return opts


# ---- paths ----------------------------------------------------------------------------------
def run_path(case, angle, spacing):
    return f"results/runs/{case}/angle{fmt(angle)}/dx{fmt(spacing)}.nc"


def analysis_path(case, angle, spacing):
    return f"results/analysis/{case}/angle{fmt(angle)}/dx{fmt(spacing)}.nc"


def figure_paths(cfg):
    return [f"results/figures/{c}_{n}.png" for c in cfg["cases"] for n in FIGURES]


TABLES = [f"results/tables/{v}.csv" for v in ("error_pct", "delta_nu", "delta_nu_rel", "delta_nu_at_bound")]


def all_analyses(wildcards=None):
    return [analysis_path(c, a, s) for c, a, s, _ in all_runs(config)]


def ablation_runs(cfg):
    """(variant, normal_gravity_scale, case, angle, spacing) of every ablation run."""
    ab = cfg["ablation"]
    return [(v, g, c, a, s) for v in ab["variants"] for g in ab["normal_gravity_scales"]
            for c in ab["cases"] for a in ab["angles"] for s in ab["spacings"]]


def ablation_path(kind, variant, ngs, case, angle, spacing):
    return (f"results/ablation/{kind}/{variant}/ngs{fmt(ngs)}/{case}/angle{fmt(angle)}/"
            f"dx{fmt(spacing)}.nc")


def ablation_analyses(wildcards=None):
    return [ablation_path("analysis", *r) for r in ablation_runs(config)]


def ablation_targets():
    return ["results/ablation.nc"] if config["ablation"]["variants"] else []


def all_targets():
    return ["results/summary.nc"] + TABLES + figure_paths(config)


# ---- per-run parameters (the only config a job sees, so only its changes rerun it) ------------
def simulate_sets(wildcards, scheme_extra=None, run_extra=None):
    """``--set key=value`` arguments of one run (physics, scheme), shell-quoted."""
    opts = {k: config["physics"][k] for k in PHYSICS_KEYS}
    opts.update(run_extra or {})
    opts.update(config["scheme"])
    opts.update(scheme_extra or {})
    return " ".join(f"--set {shlex.quote(f'{k}={v}')}" for k, v in sorted(opts.items()))


def timing(wildcards, key):
    return config["timing"][wildcards.case][key]


def simulate_priority(wildcards):
    """Expensive runs first (cost ~ particles x steps ~ t_end / spacing^2), so that on a few
    cores the sweep does not end with one long run alone."""
    t_end = config["timing"][wildcards.case]["t_end"]
    return int(round(10.0 * t_end * (1e-3 / float(wildcards.spacing)) ** 2))


def analysis_params(wildcards):
    """analyse_run keyword arguments of one run (its case's timing and the analysis block)."""
    tm = config["timing"][wildcards.case]
    an = config["analysis"]
    return dict(t_compare=tm["t_compare"], mean_window=tm["mean_window"],
                eta_points=an["eta_points"], delta_nu_bounds=list(an["delta_nu_bounds"]),
                y_position=an["y_position"])


check_config(config)
