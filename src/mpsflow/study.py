"""The study plan: which runs a configuration asks for, their options, and its cross-checks.

The pipeline (``workflow/rules/*.smk``) validates ``config.yaml`` against its JSON schema, then
calls :func:`config_problems` for everything a schema cannot say (a comparison time that is not
an output time, a variant name that does not exist, a spacing that does not divide L, a scheme
option that ``Scheme`` refuses); every message names the config key.  The run lists and the
per-run options below are the only place the sweeps are enumerated.

Sweeps (each a list of tuples):

* ``main_runs``: case x angle x spacing, the paper's study (``results/runs/...``);
* ``ablation_runs``: variant x normal_gravity_scale x case x angle x spacing;
* ``dt_study_runs``: variant x dt_max x case x angle x spacing;
* ``ensemble_runs``: variant x case x angle x spacing x seed;
* ``normal_gravity_runs``: the ablation runs the normal-gravity claims rest on;
* ``scheme_study_runs``: a variant on the main grid with the main timing;
* ``L_study_runs``: variant x L x case x angle x spacing;
* ``validation_runs``: case x preset x spacing, the flows beyond the paper (``validation``);
  ``validation_twin_runs``: the same with each of a case's ``twins`` (Scheme options over the
  run's), whose spread the collection reports.
"""
from __future__ import annotations

import jsonschema

from . import cases
from .scheme import PRESETS, ConfigError, RunParams, Scheme, check_compatible

PHYSICS_KEYS = ("nu", "rho", "g", "L", "periodic_length", "normal_gravity_scale")
TIMING_KEYS = ("t_end", "t_compare", "mean_window", "output_interval", "t_spinup")


def fmt(x) -> str:
    """How numbers appear in paths: 2, 7.5, 0.0002 (``f"{x:g}"``)."""
    return f"{float(x):g}"


def merged_timing(cfg, case, override=None) -> dict:
    """timing.{case} with the keys of ``override[case]`` replaced (ablation / ensemble blocks)."""
    return {**cfg["timing"][case], **(override or {}).get(case, {})}


def timing_problems(tm: dict, key: str) -> list[str]:
    """What is wrong with one case's timing block ``tm`` (config key ``key``)."""
    te, tc, w, dt = tm["t_end"], tm["t_compare"], tm["mean_window"], tm["output_interval"]
    out = []
    if dt > te * (1 + 1e-12):
        out.append(f"config key '{key}.output_interval': output_interval={dt} is longer than "
                   f"t_end={te}; it must be <= t_end")
    if tc > te * (1 + 1e-12):
        out.append(f"config key '{key}.t_compare': {tc} is past t_end={te}")
    times = [("t_compare", tc), ("t_end", te)]
    ts = tm.get("t_spinup")
    if ts is not None:
        times.append(("t_spinup", ts))
        if ts > te * (1 + 1e-12):
            out.append(f"config key '{key}.t_spinup': {ts} is past t_end={te}")
    for nm, val in times:
        ratio = val / dt
        if abs(ratio - round(ratio)) > 1e-6 * max(ratio, 1.0):
            out.append(f"config key '{key}.{nm}': {val} is not a multiple of output_interval={dt}")
    if w > tc * (1 + 1e-12):
        out.append(f"config key '{key}.mean_window': {w} is longer than t_compare={tc}")
    return out


def run_cost(case, angle, spacing, t_end) -> float:
    """A run's cost estimate, for the order the pipeline starts its simulations in (the
    costliest first, so that the sweep's last jobs are short and no core waits on one long run
    at its end): particle-steps, ~ t_end / spacing^2 at the fixed time step, times the growth of
    the cost per particle-step with the inclination (the case's ``cost_per_degree``).  Units:
    seconds of simulated time of a 1 mm run at 0 deg."""
    return (float(t_end) * (1e-3 / float(spacing)) ** 2
            * (1.0 + cases.get(case).cost_per_degree * float(angle)))


# ---- the sweeps ---------------------------------------------------------------------------------
def main_runs(cfg):
    """(case, angle, spacing) of every run of the main study."""
    return [(c, a, s) for c in cfg["cases"] for a in cfg["angles"] for s in cfg["spacings"]]


def ablation_variants(cfg) -> list[str]:
    """The ablation's variants that run: ``ablation.run`` where it names some, else all."""
    ab = cfg["ablation"]
    return list(ab.get("run") or ab["variants"])


def ablation_runs(cfg):
    """(variant, normal_gravity_scale, case, angle, spacing) of every ablation run."""
    ab = cfg["ablation"]
    return [(v, g, c, a, s) for v in ablation_variants(cfg) for g in ab["normal_gravity_scales"]
            for c in ab["cases"] for a in ab["angles"] for s in ab["spacings"]]


def dt_study_runs(cfg):
    """(variant, dt_max, case, angle, spacing) of every run of the ablation dt study."""
    d = cfg["ablation"]["dt_study"]
    return [(v, dt, c, a, s) for v in d["variants"] for dt in d["dt_max"]
            for c in d["cases"] for a in d["angles"] for s in d["spacings"]]


def ensemble_runs(cfg):
    """(variant, case, angle, spacing, seed) of every ensemble run."""
    e = cfg["ensemble"]
    return [(v, c, a, s, n) for v in e["variants"] for c in e["cases"] for a in e["angles"]
            for s in e["spacings"] for n in e["seeds"]]


def normal_gravity_runs(cfg):
    """(variant, normal_gravity_scale, case, angle, spacing) of the ablation runs behind the
    normal-gravity claims (``claims.normal_gravity``)."""
    ng = cfg["claims"]["normal_gravity"]
    return [(ng["variant"], g, c, a, s) for g in cfg["ablation"]["normal_gravity_scales"]
            for c in ng["cases"] for a in ng["angles"] for s in ng["spacings"]]


def scheme_study_runs(cfg):
    """(variant, case, angle, spacing) of every run of the scheme studies: the main grid, at
    ``scheme_study_spacings`` where that is set."""
    spacings = cfg.get("scheme_study_spacings") or cfg["spacings"]
    return [(v, c, a, s) for v in cfg["scheme_studies"] for c in cfg["cases"]
            for a in cfg["angles"] for s in spacings]


def L_study_runs(cfg):
    """(variant, L, case, angle, spacing) of every run of the L-sensitivity study."""
    d = cfg["L_study"]
    return [(v, L, c, a, s) for v in d["variants"] for L in d["L"] for c in d["cases"]
            for a in d["angles"] for s in d["spacings"]]


def validation_runs(cfg):
    """(case, preset, spacing) of every run of the validation target (a case's block may give
    its own ``spacings``)."""
    v = cfg["validation"]
    return [(c, p, s) for c in v["cases"] for p in v["presets"]
            for s in (v.get(c) or {}).get("spacings", v["spacings"])]


# ---- per-run options ----------------------------------------------------------------------------
def run_options(cfg, case, angle, spacing, extra=None, timing=None) -> dict:
    """The RunParams options of one run: only what that run depends on (``timing``: its
    case's merged timing block, default ``timing.{case}``)."""
    tm = timing or cfg["timing"][case]
    opts = {k: cfg["physics"][k] for k in PHYSICS_KEYS}
    opts.update(case=case, angle=float(angle), spacing=float(spacing),
                t_end=tm["t_end"], output_interval=tm["output_interval"])
    opts.update(extra or {})
    return opts


VALIDATION_TIMING = ("t_end", "output_interval")
#: keys of a validation case block that are not the case's parameters
VALIDATION_KEYS = VALIDATION_TIMING + ("spacings", "snapshot_interval", "scheme", "twins")
#: RunParams options a validation case block may set over ``physics`` (e.g. the dam break's nu)
VALIDATION_RUN_KEYS = ("nu", "rho", "g")


def validation_block(cfg, case) -> tuple[dict, dict, dict]:
    """(timing, case parameters, run options over physics) of ``validation.{case}``, the
    case's default timing filled in (``snapshot_interval``, ``spacings`` left out)."""
    block = dict(cfg["validation"].get(case) or {})
    flow = cases.get(case)
    timing = {k: block.pop(k, flow.defaults[k]) for k in VALIDATION_TIMING}
    for k in VALIDATION_KEYS:
        block.pop(k, None)
    run = {k: block.pop(k) for k in VALIDATION_RUN_KEYS if k in block}
    return timing, block, run


def validation_options(cfg, case, spacing) -> dict:
    """The RunParams options of one validation run (physics, the case's block)."""
    timing, own, run = validation_block(cfg, case)
    opts = {k: cfg["physics"][k] for k in PHYSICS_KEYS if k != "normal_gravity_scale"}
    opts.update(run)
    opts.update(case=case, spacing=float(spacing), **timing)
    if own:
        opts["case_options"] = own
    return opts


def validation_scheme(cfg, case, preset) -> dict:
    """The Scheme options of a validation run: the preset, ``scheme``, then the case block's
    ``scheme`` (e.g. the dam break's collision model)."""
    own = (cfg["validation"].get(case) or {}).get("scheme", {})
    return {**PRESETS[preset], **cfg["scheme"], **own}


def validation_twins(cfg, case) -> list[dict]:
    """``validation.{case}.twins``: Scheme options laid over a run's, one more run of every
    preset and spacing each; the collection reports the spread of each result over a run and
    its twins (``validation.collect``), how far perturbations the solver allows move it."""
    return list((cfg["validation"].get(case) or {}).get("twins", []))


def validation_twin_runs(cfg):
    """(case, preset, spacing, twin index) of every twin run of the validation target."""
    return [(c, p, s, k) for c, p, s in validation_runs(cfg)
            for k in range(len(validation_twins(cfg, c)))]


def validation_snapshot_interval(cfg, case):
    """``validation.{case}.snapshot_interval`` (s) or None: the runs keep no snapshots."""
    return (cfg["validation"].get(case) or {}).get("snapshot_interval")


def validation_problems(cfg) -> list[str]:
    """The validation block: known flows, each case's own keys and values (``Case``), every
    run buildable (before any job)."""
    v = cfg["validation"]
    out = []
    allowed = list(cases.validation_names())
    for key in ["cases"] + [k for k in v if k not in ("cases", "presets", "spacings")]:
        names = v["cases"] if key == "cases" else [key]
        for name in names:
            if name not in allowed:
                where = "validation.cases" if key == "cases" else f"validation.{key}"
                out.append(f"config key '{where}': {name!r} is not a validation flow; choose "
                           f"one of {allowed}")
    if out:
        return out
    for case in v["cases"]:
        timing, own, _ = validation_block(cfg, case)
        flow = cases.get(case)
        try:
            flow.check_options(own)
        except ConfigError as err:
            allowed = sorted(flow.parameter_names() + list(VALIDATION_KEYS)
                             + list(VALIDATION_RUN_KEYS))
            out.append(f"config key 'validation.{case}': {err} (the block's keys: {allowed})")
            continue
        own_scheme = (v.get(case) or {}).get("scheme", {})
        if not isinstance(own_scheme, dict):
            out.append(f"config key 'validation.{case}.scheme': {own_scheme!r} must be a "
                       f"mapping of Scheme options")
            continue
        try:
            Scheme.from_dict({**cfg["scheme"], **own_scheme})
        except ConfigError as err:
            out.append(f"config key 'validation.{case}.scheme': {err}")
            continue
        twins = (v.get(case) or {}).get("twins", [])
        if not isinstance(twins, list) or not all(isinstance(w, dict) and w for w in twins):
            out.append(f"config key 'validation.{case}.twins': {twins!r} must be a list of "
                       f"non-empty mappings of Scheme options (one twin run each)")
            continue
        for k, twin in enumerate(twins):
            try:
                Scheme.from_dict({**cfg["scheme"], **own_scheme, **twin})
            except ConfigError as err:
                out.append(f"config key 'validation.{case}.twins[{k}]': {err}")
        spacings = (v.get(case) or {}).get("spacings", v["spacings"])
        if not isinstance(spacings, list) or not spacings:
            out.append(f"config key 'validation.{case}.spacings': {spacings!r} must be a "
                       f"non-empty list of spacings (m)")
            continue
        for nm in VALIDATION_TIMING:
            if not (isinstance(timing[nm], (int, float)) and timing[nm] > 0):
                out.append(f"config key 'validation.{case}.{nm}': {timing[nm]!r} must be a "
                           f"number > 0")
        if out:
            continue
        out += timing_problems({**timing, "t_compare": timing["t_end"], "mean_window": 0.0},
                               f"validation.{case}")
        snap = validation_snapshot_interval(cfg, case)
        if snap is not None:
            from .snapshots import check_interval

            try:
                check_interval(snap, timing["output_interval"], timing["t_end"])
            except ValueError as err:
                out.append(f"config key 'validation.{case}.snapshot_interval': {err}")
        for preset in v["presets"]:
            for spacing in spacings:
                try:
                    params = RunParams.from_dict(validation_options(cfg, case, spacing))
                    check_compatible(params, Scheme.from_dict(
                        validation_scheme(cfg, case, preset)))
                except ConfigError as err:
                    key = {"spacing": f"validation.{case}.spacings" if "spacings" in
                           (v.get(case) or {}) else "validation.spacings"}.get(
                        err.key, f"validation.{case}")
                    if err.key in PHYSICS_KEYS:
                        key = f"physics.{err.key}"
                    out.append(f"config key '{key}': {err}")
    return list(dict.fromkeys(out))


def scheme_options(cfg, variant=None, block="ablation", extra=None) -> dict:
    """The Scheme options of one run: ``scheme`` with the variant's options over it."""
    opts = dict(cfg["scheme"])
    if variant is not None:
        opts.update(cfg[block]["variants"][variant])
    opts.update(extra or {})
    return opts


def analysis_params(cfg, case, timing_override=None, labels=None) -> dict:
    """``analysis.analyse_run`` keyword arguments of one run of ``case``."""
    tm = merged_timing(cfg, case, timing_override)
    an = cfg["analysis"]
    out = dict(t_compare=tm["t_compare"], mean_window=tm["mean_window"],
               t_spinup=tm.get("t_spinup"), eta_points=an["eta_points"],
               delta_nu_bounds=list(an["delta_nu_bounds"]), y_position=an["y_position"])
    if labels:
        out["labels"] = labels
    return out


# ---- validation ---------------------------------------------------------------------------------
def schema_errors(cfg, schema) -> list[str]:
    """Every violation of the JSON ``schema``, each naming its config key (before defaults)."""
    validator = jsonschema.Draft202012Validator(schema)
    out = []
    for err in sorted(validator.iter_errors(cfg), key=lambda e: [str(p) for p in e.absolute_path]):
        key = ".".join(str(p) for p in err.absolute_path) or "<top level>"
        allowed = f" (allowed: {err.validator_value})" if err.validator == "enum" else ""
        out.append(f"config key '{key}': {err.message}{allowed}")
    return out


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


def _names_problems(cfg, names, key):
    known = sorted(cfg["ablation"]["variants"])
    return [f"config key '{key}': {n!r} is not one of ablation.variants ({known})"
            for n in names if n not in cfg["ablation"]["variants"]]


def _scheme_problems(cfg):
    out = []
    try:
        Scheme.from_dict(cfg["scheme"])
    except ConfigError as err:
        out.append(f"config key 'scheme': {err}")
    for block in ("ablation", "ensemble"):
        for name, opts in cfg[block]["variants"].items():
            try:
                Scheme.from_dict({**cfg["scheme"], **opts})
            except ConfigError as err:
                out.append(f"config key '{block}.variants.{name}': {err}")
    d = cfg["ablation"]["dt_study"]
    for name in d["variants"]:
        for dt in d["dt_max"]:
            try:
                Scheme.from_dict(scheme_options(cfg, name, extra={"dt_max": dt})
                                 if name in cfg["ablation"]["variants"] else {})
            except ConfigError as err:
                out.append(f"config key 'ablation.dt_study.dt_max': {err}")
    return out


def _timing_blocks(cfg):
    """(merged timing, config key) of every case of every sweep that is switched on."""
    ab, ens = cfg["ablation"], cfg["ensemble"]
    out = [(merged_timing(cfg, c), f"timing.{c}") for c in cfg["cases"]]
    ab_cases = set()
    if ab["variants"]:
        ab_cases |= set(ab["cases"])
    if ab["dt_study"]["variants"]:
        ab_cases |= set(ab["dt_study"]["cases"])
    if cfg["L_study"]["variants"]:
        ab_cases |= set(cfg["L_study"]["cases"])
    if ab["variants"] and cfg["claims"]["normal_gravity"]["variant"] in ab["variants"]:
        ab_cases |= set(cfg["claims"]["normal_gravity"]["cases"])
    out += [(merged_timing(cfg, c, ab["timing"]), f"ablation.timing.{c}") for c in sorted(ab_cases)]
    if ens["variants"]:
        out += [(merged_timing(cfg, c, ens["timing"]), f"ensemble.timing.{c}") for c in ens["cases"]]
    return out


def _run_problems(cfg):
    """Every run of every sweep built as RunParams (and checked against its scheme)."""
    ab, ens = cfg["ablation"], cfg["ensemble"]

    def t(case, block):
        return merged_timing(cfg, case, block)

    runs = [(c, a, s, {}, t(c, None), None, "ablation") for c, a, s in main_runs(cfg)]
    runs += [(c, a, s, {"normal_gravity_scale": g}, t(c, ab["timing"]), v, "ablation")
             for v, g, c, a, s in ablation_runs(cfg)]
    runs += [(c, a, s, {"normal_gravity_scale": ab["dt_study"]["normal_gravity_scale"]},
              t(c, ab["timing"]), v, "ablation") for v, _, c, a, s in dt_study_runs(cfg)
             if v in ab["variants"]]
    runs += [(c, a, s, {"perturbation": ens["perturbation"], "seed": n}, t(c, ens["timing"]), v,
              "ensemble") for v, c, a, s, n in ensemble_runs(cfg)]
    runs += [(c, a, s, {}, t(c, None), v, "ablation") for v, c, a, s in scheme_study_runs(cfg)
             if v in ab["variants"]]
    runs += [(c, a, s, {"L": L}, t(c, ab["timing"]), v, "ablation")
             for v, L, c, a, s in L_study_runs(cfg) if v in ab["variants"]]
    if cfg["claims"]["normal_gravity"]["variant"] in ab["variants"]:
        runs += [(c, a, s, {"normal_gravity_scale": g}, t(c, ab["timing"]), v, "ablation")
                 for v, g, c, a, s in normal_gravity_runs(cfg)]
    out = []
    for case, angle, spacing, extra, tm, variant, block in runs:
        try:
            params = RunParams.from_dict(run_options(cfg, case, angle, spacing, extra, tm))
            check_compatible(params, Scheme.from_dict(scheme_options(cfg, variant, block)))
        except ConfigError as err:
            if "L" in extra and err.key in ("L", "spacing"):
                out.append(f"config key 'L_study': {err}")
            else:
                out.append(f"config key{_run_error_key(err, case)}: {err}")
    return out


def _particles_problems(cfg):
    """The particles block: its run, snapshot times and layers."""
    from .scheme import PRESETS
    from .snapshots import check_interval

    p = cfg.get("particles")
    if not p:
        return []
    problems = []
    opts = run_options(cfg, p["case"], p["angle"], p["spacing"],
                       {"t_end": p["t_end"], "output_interval": p["output_interval"]})
    try:
        params = RunParams.from_dict(opts)
        steps = params.t_end / params.output_interval
        if abs(steps - round(steps)) > 1e-6 * steps:
            problems.append(f"config key 'particles.t_end': {p['t_end']} is not a multiple of "
                            f"particles.output_interval={p['output_interval']}")
        check_interval(p["snapshot_interval"], params.output_interval, params.t_end)
    except ConfigError as err:
        problems.append(f"config key 'particles': {err}")
    except ValueError as err:
        problems.append(f"config key 'particles.snapshot_interval': {err}")
    for preset in p["presets"]:
        try:
            Scheme.from_dict({**PRESETS[preset], **cfg["scheme"]})
        except ConfigError as err:
            problems.append(f"config key 'particles.presets' ({preset}) with 'scheme': {err}")
    dt = p["snapshot_interval"]
    for t in p["times"]:
        k = t / dt
        if t > p["t_end"] * (1 + 1e-12) or abs(k - round(k)) > 1e-6 * max(k, 1.0):
            problems.append(f"config key 'particles.times': {t} is not a snapshot time (a "
                            f"multiple of particles.snapshot_interval={dt} up to t_end="
                            f"{p['t_end']})")
    from . import cases

    top_wall = cases.get(p["case"]).top_wall
    n_layers = round(cfg["physics"]["L"] / p["spacing"]) - int(top_wall)
    for row in p["rows"]:
        if not 1 <= row <= n_layers:
            problems.append(f"config key 'particles.rows': {row} is not a fluid layer (1 .. "
                            f"{n_layers} at spacing {p['spacing']})")
    return problems


def config_problems(cfg) -> list[str]:
    """Every cross-check of a configuration (after the schema filled its defaults), each
    naming its config key; an empty list when the configuration can run."""
    problems = _scheme_problems(cfg)
    for tm, key in _timing_blocks(cfg):
        problems += timing_problems(tm, key)
    lo, hi = cfg["analysis"]["delta_nu_bounds"]
    if not lo < 1 < hi:
        problems.append(
            f"config key 'analysis.delta_nu_bounds': [{lo}, {hi}] must satisfy lo < 1 < hi")
    problems += _names_problems(cfg, cfg["ablation"].get("run", []), "ablation.run")
    problems += _names_problems(cfg, cfg["ablation"]["dt_study"]["variants"],
                                "ablation.dt_study.variants")
    problems += _names_problems(cfg, cfg["scheme_studies"], "scheme_studies")
    problems += _names_problems(cfg, cfg["L_study"]["variants"], "L_study.variants")
    if not problems:  # the runs are built only from options that passed the checks above
        problems += _run_problems(cfg)
    problems += _particles_problems(cfg)
    if "validation" in cfg:
        problems += validation_problems(cfg)
    return list(dict.fromkeys(problems))
