"""The command line ``mpsflow``: ``simulate`` runs one case into a netCDF file, ``analyse`` compares
a run file with the series solution, ``options`` lists every option with its default.

User errors (bad option, unknown key, impossible value, an --out that cannot be written) exit with
status 2 and one message that names the key, the value and what is allowed, before any compute and
without writing a file or creating a directory.  A run that fails a health check exits with status
3, names the step and the reason, and writes no result file.  A failure while writing the result
exits with status 1 (the atomic writer leaves no file at --out); an interrupt (Ctrl-C) with 130.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from .scheme import (CASES, PRESETS, ConfigError, RunParams, Scheme, check_compatible,
                     scheme_preset, split_options)


DESCRIPTION = """mpsflow: a Moving Particle Semi-implicit (MPS) solver for the Poiseuille flow and the
falling film of Motezuki & Cheng, and the analysis of its numerical damping."""

EPILOG = """examples:
  mpsflow simulate --case poiseuille --angle 5 --spacing 0.0005 --out run.nc
  mpsflow analyse run.nc    error and fitted delta-nu of run.nc against the series solution
  mpsflow options           every run and scheme option with its default

exit status: 0 done; 1 the result could not be written; 2 bad input (named in the message,
nothing computed or written); 3 a run failed a health check (no result file); 130 interrupted."""


class _VersionAction(argparse.Action):
    """``--version``: the package version and the git commit of its source tree."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from . import __version__
        from .io import git_commit

        print(f"mpsflow {__version__} (git commit {git_commit()})")
        parser.exit(0)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: same shape as ours, status 2
        self.exit(2, f"mpsflow: error: {message}\n")


def _parse_sets(pairs):
    values = {}
    for item in pairs or []:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected key=value")
        key, val = item.split("=", 1)
        key = key.strip()
        if not key:
            raise ConfigError(f"--set {item!r}: empty key")
        val = val.strip()
        if key in values and values[key] != val:
            raise ConfigError(
                f"--set {key} is given twice with different values ({values[key]!r} and "
                f"{val!r}); give each key at most once")
        values[key] = val
    return values


def check_out(raw: str) -> Path:
    """Validate --out before any compute, creating nothing: a .nc file name whose directory
    exists or can be created, and is writable (probed with a temporary file that is removed)."""
    out = Path(raw)
    if out.suffix != ".nc":
        raise ConfigError(f"--out={raw!r} must name a .nc file (e.g. run.nc)")
    try:
        if out.is_dir():
            raise ConfigError(f"--out={raw!r} is an existing directory; it must name a .nc file")
        anc = out.absolute().parent
        while not anc.exists():
            anc = anc.parent
        if not anc.is_dir():
            raise ConfigError(
                f"--out={raw!r}: its directory cannot be created because {str(anc)!r} is a file, "
                f"not a directory; choose a path in a writable directory")
        fd, probe = tempfile.mkstemp(prefix=".mpsflow-probe-", dir=anc)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(
            f"--out={raw!r}: cannot write there ({exc.strerror or exc}); choose a path in a "
            f"writable directory") from None
    return out


def build_options(args) -> tuple[RunParams, Scheme]:
    """Resolve and validate the command-line options (raises ConfigError)."""
    run = {"case": args.case, "angle": args.angle, "spacing": args.spacing}
    if args.t_end is not None:
        run["t_end"] = args.t_end
    if args.output_interval is not None:
        run["output_interval"] = args.output_interval
    extra_run, scheme_opts = split_options(_parse_sets(args.set))
    for k in extra_run:
        if k in ("case", "angle", "spacing", "t_end", "output_interval"):
            raise ConfigError(f"--set {k}=...: give {k} with its own option (--{k.replace('_', '-')})")
    run.update(extra_run)
    if run.get("case") == "falling_film" and args.t_end is None and "t_end" not in extra_run:
        run["t_end"] = 1.5
    params = RunParams.from_dict(run)
    scheme = scheme_preset(args.preset, **scheme_opts)
    check_compatible(params, scheme)
    steps = params.t_end / params.output_interval
    if abs(steps - round(steps)) > 1e-6 * steps:
        raise ConfigError(
            f"t_end={params.t_end!r} must be a whole multiple of output_interval="
            f"{params.output_interval!r} (ratio {steps:.6g})")
    return params, scheme


def _write_out(ds, out: Path, raw: str) -> bool:
    """Write ``ds`` to the checked ``--out`` atomically; on failure say so (the atomic writer
    leaves nothing there) and return False, for exit status 1."""
    from .io import write_netcdf_atomic

    try:
        write_netcdf_atomic(ds, out)
    except OSError as exc:
        print(f"mpsflow: error: could not write --out={raw!r}: {exc}; no file was left there",
              file=sys.stderr)
        return False
    return True


def _cmd_simulate(args):
    params, scheme = build_options(args)
    if args.threads < 1:
        raise ConfigError(f"--threads={args.threads!r} must be an integer >= 1")
    out = check_out(args.out)
    # libgomp (numba's 'omp' threading layer) spins idle threads by default; on a shared or
    # oversubscribed machine that makes 2-thread runs ~15x slower (docs/reliability.md).  Must be
    # set before the first parallel kernel loads the library; an explicit setting wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import numba  # one thread unless asked: at these sizes a parallel launch costs more than it saves

    if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
        raise ConfigError(
            f"--threads={args.threads!r} must lie in [1, {numba.config.NUMBA_NUM_THREADS}] "
            f"(NUMBA_NUM_THREADS)")
    numba.set_num_threads(args.threads)
    from .solver import Simulation, SimulationError

    sim = Simulation(params, scheme, progress=not args.quiet)
    try:
        rec = sim.run()
    except SimulationError as exc:
        print(f"mpsflow: simulation failed: {exc}", file=sys.stderr)
        return 3
    if not _write_out(rec.to_dataset(sim), out, args.out):
        return 1
    st = sim.stats()
    if not args.quiet:
        print(f"[mpsflow] wrote {out}: {st['steps']} steps, {st['wall_time_s']:.1f} s, "
              f"{st.get('particle_steps_per_s', 0) / 1e6:.2f} M particle-steps/s, "
              f"PPE iterations mean {st['ppe_iterations_mean']:.1f}", file=sys.stderr)
    return 0


def _cmd_analyse(args):
    """One run file against the series solution (``study.analyse_run``): prints the error and
    the fitted delta-nu of the snapshot and of the window mean; ``--out`` keeps the analysis."""
    run_path = Path(args.run)
    if run_path.suffix != ".nc" or not run_path.is_file():
        raise ConfigError(f"RUN={args.run!r} must be an existing .nc run file (mpsflow simulate "
                          f"--out ...)")
    out = check_out(args.out) if args.out else None
    if args.t_compare is not None and not args.t_compare > 0:
        raise ConfigError(f"--t-compare={args.t_compare!r} must be > 0 (s): the runs start from "
                          f"rest, where there is nothing to compare")
    if args.mean_window is not None and not args.mean_window >= 0:
        raise ConfigError(f"--mean-window={args.mean_window!r} must be >= 0 (s)")
    if args.eta_points < 2:
        raise ConfigError(f"--eta-points={args.eta_points!r} must be an integer >= 2")
    lo, hi = args.delta_nu_bounds
    if not 0 < lo < hi:
        raise ConfigError(f"--delta-nu-bounds={lo!r} {hi!r} must satisfy 0 < LO < HI "
                          f"(multiples of nu)")
    import xarray as xr

    from .study import analyse_run

    try:
        run = xr.load_dataset(run_path)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"RUN={args.run!r} cannot be read as netCDF ({exc})") from None
    if "vx" not in run or "time" not in run.coords:
        raise ConfigError(f"RUN={args.run!r} is not an mpsflow run file: it has no vx(time, y) "
                          f"(variables: {sorted(run.data_vars)})")
    times = run["time"].values
    t_compare = float(times[-1]) if args.t_compare is None else args.t_compare
    window = t_compare / 2 if args.mean_window is None else args.mean_window
    try:
        ds = analyse_run(run, t_compare=t_compare, mean_window=window,
                         eta_points=args.eta_points, delta_nu_bounds=(lo, hi),
                         y_position=args.y_position)
    except ValueError as exc:  # t_compare not an output time, window before t = 0, ...
        msg = str(exc)
        for key in ("t_compare", "mean_window"):
            msg = msg.replace(f"{key}=", f"--{key.replace('_', '-')}=")
        raise ConfigError(f"{args.run}: {msg}") from None
    a = ds.attrs
    print(f"{a['case']}, {a['angle']:g} deg, l0 = {a['spacing']:g} m: the snapshot at "
          f"t = {t_compare:g} s and the mean over [{a['window_start']:g}, {t_compare:g}] s "
          f"({a['n_window_times']} outputs) against the series solution")
    for comp in ds["comparison"].values:
        one = ds.sel(comparison=comp)
        bound = "  (at a bound of the fit)" if int(one["delta_nu_at_bound"]) else ""
        print(f"  {comp:8s}  error {float(one['error_pct']):8.4g} %   delta_nu "
              f"{float(one['delta_nu']):+.4g} m2/s = {float(one['delta_nu_rel']):+.4g} nu{bound}")
    if out is not None:
        if not _write_out(ds, out, args.out):
            return 1
        print(f"  wrote {out}")
    return 0


def _cmd_options(args):
    print("run options (RunParams):")
    for k, v in RunParams().to_dict().items():
        print(f"  {k} = {v!r}")
    print("scheme options (Scheme):")
    for k, v in Scheme().to_dict().items():
        print(f"  {k} = {v!r}")
    return 0


def make_parser():
    p = _Parser(prog="mpsflow", description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action=_VersionAction,
                   help="print the package version and git commit, and exit")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="run one case and write its netCDF profile file")
    s.error = p.error
    s.add_argument("--case", required=True, choices=CASES)
    s.add_argument("--angle", required=True, type=float, help="inclination in degrees")
    s.add_argument("--spacing", required=True, type=float, help="particle spacing l0 in m")
    s.add_argument("--t-end", type=float, default=None,
                   help="simulated time in s (default 5 for poiseuille, 1.5 for falling_film)")
    s.add_argument("--output-interval", type=float, default=None, help="profile interval in s")
    s.add_argument("--preset", default="paper", choices=sorted(PRESETS),
                   help="named scheme: 'paper' (default, the paper's lineage) or 'consistent' "
                        "(does not damp, docs/damping.md); --set options apply on top")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="any run or scheme option (see `mpsflow options`); repeatable")
    s.add_argument("--threads", type=int, default=1,
                   help="numba threads (default 1: the paper's cases are too small to gain from "
                        "more; use 2+ for boxes of tens of thousands of particles)")
    s.add_argument("--quiet", action="store_true", help="no progress messages")
    s.add_argument("--out", required=True, help="output .nc file (written atomically)")
    s.set_defaults(func=_cmd_simulate)
    a = sub.add_parser("analyse", help="compare one run file with the series solution: error "
                                       "and fitted delta-nu (paper Figs. 5, 6, 9, 10)")
    a.error = p.error
    a.add_argument("run", metavar="RUN", help="a run file written by `mpsflow simulate`")
    a.add_argument("--t-compare", type=float, default=None,
                   help="comparison time in s, an output time of the run (default: its last)")
    a.add_argument("--mean-window", type=float, default=None,
                   help="length in s of the averaging window that ends at --t-compare "
                        "(default: half of --t-compare, as in config.yaml)")
    a.add_argument("--eta-points", type=int, default=51, help="points of the y/L grid")
    a.add_argument("--delta-nu-bounds", type=float, nargs=2, default=(0.02, 50.0),
                   metavar=("LO", "HI"), help="search interval of the delta-nu fit, multiples "
                                              "of nu (default 0.02 50)")
    a.add_argument("--y-position", choices=("mean", "nominal"), default="mean",
                   help="compare each layer at its measured mean height (default) or at j l0")
    a.add_argument("--out", default=None, help="write the analysis dataset here (.nc, atomic)")
    a.set_defaults(func=_cmd_analyse)
    o = sub.add_parser("options", help="list every run and scheme option with its default")
    o.set_defaults(func=_cmd_options)
    return p


def main(argv=None):
    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"mpsflow: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mpsflow: interrupted; no output was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
