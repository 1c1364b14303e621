# Helpers of the particle rules (particles.smk): paths, config checks.  Uses the helpers of
# common.smk (fmt, cases).
from mpsflow.scheme import PRESETS, ConfigError, RunParams, Scheme
from mpsflow.snapshots import check_interval
from mpsflow.study import run_options


PARTICLE_FIGURES = ("pressure_deviation", "velocity_ratio", "row_force")


def particle_run_path(preset):
    p = config["particles"]
    return (f"results/particles/runs/{preset}/{p['case']}/angle{fmt(p['angle'])}/"
            f"dx{fmt(p['spacing'])}.nc")


def particles_outputs():
    return [f"results/figures/particles_{n}.png" for n in PARTICLE_FIGURES] + [
        "results/tables/particles_row_force.csv"
    ]


def check_particles_config(cfg):
    """The particles block's run, snapshot times and layers, before any job."""
    p = cfg["particles"]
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
    try:
        n_layers = cases.build(RunParams.from_dict(opts)).layer_y.size
    except ConfigError:
        n_layers = 0  # reported above
    for row in p["rows"]:
        if not 1 <= row <= n_layers:
            problems.append(f"config key 'particles.rows': {row} is not a fluid layer (1 .. "
                            f"{n_layers} at spacing {p['spacing']})")
    if problems:
        raise WorkflowError("invalid configuration:\n  " + "\n  ".join(problems))


check_particles_config(config)
