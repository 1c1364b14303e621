"""The command line ``mpsflow``: ``simulate`` runs one case into a netCDF file, ``analyse`` compares
a run file with the series solution, ``plot`` and ``export`` draw a run's particle snapshots or
write them for ParaView, ``compare-reference`` lists the cells of a sweep's tables that moved
from the reference set, ``options`` lists every option with its default.

User errors (bad option, unknown key, impossible value, an --out that cannot be written) exit with
status 2 and one message that names the key, the value and what is allowed, before any compute and
without writing a file or creating a directory.  A run that fails a health check exits with status
3, names the step and the reason, and writes no result file.  A failure while writing the result
exits with status 1 (the atomic writer leaves no file at --out); an interrupt (Ctrl-C) with 130.

``--checkpoint-interval`` / ``--checkpoint-every-s`` write checkpoints beside --out and
``--resume`` continues from the newest one (``checkpoint.py``, docs/reliability.md): a
checkpoint of other options is refused with status 2, naming them; an unreadable one is
removed with a warning and the next older one (or t = 0) taken.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from . import cases
from .scheme import (PRESETS, ConfigError, RunParams, Scheme, check_compatible, scheme_preset,
                     split_options)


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
    """Resolve and validate the command-line options (raises ConfigError).  What is not given
    takes the case's reference setting (``Case.defaults``); ``--set NAME=V`` of a case
    parameter (``Case.parameters``, e.g. U of couette) goes to its ``case_options``."""
    case = cases.get(args.case)
    if args.angle is not None and not case.inclined:
        raise ConfigError(f"--angle={args.angle!r}: the {case.name} case has no inclination "
                          f"(only {[n for n, c in cases.CASES.items() if c.inclined]} have one)")
    sets = _parse_sets(args.set)
    own = {k: sets.pop(k) for k in list(sets) if k in case.parameter_names()}
    extra_run, scheme_opts = split_options(sets)
    for k in extra_run:
        if k in ("case", "angle", "spacing", "t_end", "output_interval"):
            raise ConfigError(f"--set {k}=...: give {k} with its own option (--{k.replace('_', '-')})")
    run = {"case": case.name}
    for key, given in (("angle", args.angle), ("spacing", args.spacing),
                       ("t_end", args.t_end), ("output_interval", args.output_interval)):
        if given is not None:
            run[key] = given
        elif key in case.defaults:
            run[key] = case.defaults[key]
    run.update(extra_run)
    if own:
        run["case_options"] = own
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
    _check_snapshot_interval(args, params)
    if args.threads < 1:
        raise ConfigError(f"--threads={args.threads!r} must be an integer >= 1")
    out = check_out(args.out)
    from . import checkpoint

    every, every_s = checkpoint.check_flags(args.checkpoint_interval, args.checkpoint_every_s,
                                            params.output_interval)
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

    resume = checkpoint.find_resume(out, params, scheme) if args.resume else None
    sim = Simulation(params, scheme, progress=not args.quiet)
    _attach_snapshots(sim, args)  # before a restore, which fills in its snapshots so far
    rec = checkpoint.restore(sim, resume) if resume is not None else None
    if resume is not None and not args.quiet:
        print(f"[mpsflow] resuming from {resume.path} (t = {resume.time:g} s, step "
              f"{sim.step_count})", file=sys.stderr)
    ckpt = None
    if every or every_s:
        ckpt = checkpoint.Checkpointer(out, every, every_s,
                                       resumed_from=resume.path if resume else None)
    try:
        rec = sim.run(recorder=rec, checkpoint=ckpt)
    except SimulationError as exc:
        print(f"mpsflow: simulation failed: {exc}", file=sys.stderr)
        checkpoint.remove_all(out)  # a resume would only fail the same way
        return 3
    if not _write_out(_with_snapshots(rec.to_dataset(sim), sim), out, args.out):
        return 1
    checkpoint.remove_all(out)
    if ckpt is not None and ckpt.count and not args.quiet:
        print(f"[mpsflow] {ckpt.count} checkpoints written in {ckpt.seconds:.2f} s "
              f"(the last {ckpt.bytes / 1e6:.2f} MB); all removed", file=sys.stderr)
    st = sim.stats()
    if not args.quiet:
        print(f"[mpsflow] wrote {out}: {st['steps']} steps, {st['wall_time_s']:.1f} s, "
              f"{st.get('particle_steps_per_s', 0) / 1e6:.2f} M particle-steps/s, "
              f"PPE iterations mean {st['ppe_iterations_mean']:.1f}", file=sys.stderr)
    return 0


def _cmd_analyse(args):
    """One run file against the series solution (``analysis.analyse_run``): prints the error and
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

    from .analysis import analyse_run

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


def _cmd_compare_reference(args):
    """Cells of a fresh sweep's tables that moved from the reference set (docs/results):
    exit 0 when none moved, 1 when some did (each printed), 2 on bad input."""
    from .reference import compare

    if not args.rtol >= 0:
        raise ConfigError(f"--rtol={args.rtol!r} must be >= 0")
    try:
        moved = compare(args.results, args.reference, rtol=args.rtol)
    except (FileNotFoundError, ValueError) as exc:
        raise ConfigError(str(exc)) from None
    for m in moved:
        print(m)
    tables = sorted({m.table for m in moved})
    print(f"{len(moved)} cell(s) moved beyond rtol={args.rtol:g}"
          + (f" in {len(tables)} table(s)" if moved else "")
          + f" ({args.results} against {args.reference})", file=sys.stderr)
    return 1 if moved else 0


def _add_compare_reference(sub, error):
    c = sub.add_parser("compare-reference",
                       help="list the cells of a fresh sweep's tables that moved from the "
                            "reference result set in docs/results (a regression check)")
    c.error = error
    c.add_argument("--results", default="results/tables",
                   help="the fresh tables (default results/tables)")
    c.add_argument("--reference", default="docs/results",
                   help="the reference set written by `snakemake -j2 reference` "
                        "(default docs/results)")
    c.add_argument("--rtol", type=float, default=1e-6,
                   help="relative tolerance of a number (default 1e-6; the tables print 4-5 "
                        "significant digits)")
    c.set_defaults(func=_cmd_compare_reference)


def _cmd_options(args):
    print("run options (RunParams):")
    for k, v in RunParams().to_dict().items():
        print(f"  {k} = {v!r}")
    for case in cases.CASES.values():
        for p in case.parameters:
            print(f"  {p.name} = {p.default!r}  ({case.name}: {p.doc})")
    print("scheme options (Scheme):")
    for k, v in Scheme().to_dict().items():
        print(f"  {k} = {v!r}")
    return 0


# ---- particle snapshots (snapshots.py), their pictures and ParaView export --------------------
def _add_snapshot_argument(s):
    s.add_argument("--snapshot-interval", type=float, default=None, metavar="DT",
                   help="also store every particle's state every DT s in the run file (a "
                        "multiple of the output interval; README 'Output contract')")


def _check_snapshot_interval(args, params):
    """--snapshot-interval: a whole multiple of the output interval, at most t_end."""
    if args.snapshot_interval is None:
        return
    from .snapshots import check_interval

    try:
        check_interval(args.snapshot_interval, params.output_interval, params.t_end)
    except ValueError as exc:
        msg = str(exc)
        for key in ("snapshot_interval", "output_interval", "t_end"):
            msg = msg.replace(f"{key}=", f"--{key.replace('_', '-')}=")
        raise ConfigError(msg) from None


def _attach_snapshots(sim, args):
    if args.snapshot_interval is not None:
        from .snapshots import SnapshotRecorder

        sim.snapshots = SnapshotRecorder(sim, args.snapshot_interval)


def _with_snapshots(ds, sim):
    return ds if sim.snapshots is None else sim.snapshots.add_to(ds)


def _check_new_file(raw: str, option: str, suffixes) -> Path:
    """An output file option (``--out F.png``, ``--animate A.gif``) before any work: the
    suffix, not a directory, a writable (or creatable) directory; creates nothing."""
    out = Path(raw)
    if out.suffix.lower() not in suffixes:
        raise ConfigError(f"{option}={raw!r} must name a {' or '.join(suffixes)} file")
    _check_writable_place(out, raw, option)
    return out


def _check_writable_place(out: Path, raw: str, option: str):
    try:
        if out.exists() and (out.is_dir() != (option == "--vtk")):
            what = "an existing directory" if out.is_dir() else "an existing file"
            raise ConfigError(f"{option}={raw!r} is {what}; it must name "
                              f"{'a directory' if option == '--vtk' else 'a file'}")
        anc = out.absolute() if option == "--vtk" else out.absolute().parent
        while not anc.exists():
            anc = anc.parent
        if not anc.is_dir():
            raise ConfigError(f"{option}={raw!r}: {str(anc)!r} is a file, not a directory")
        fd, probe = tempfile.mkstemp(prefix=".mpsflow-probe-", dir=anc)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(f"{option}={raw!r}: cannot write there ({exc.strerror or exc}); "
                          f"choose a path in a writable directory") from None


def _open_snapshots(raw: str):
    """RUN: an existing run file with particle snapshots (snapshots.load_snapshots)."""
    import xarray as xr

    from .snapshots import SnapshotsMissing, load_snapshots

    path = Path(raw)
    if path.suffix != ".nc" or not path.is_file():
        raise ConfigError(f"RUN={raw!r} must be an existing .nc run file (mpsflow simulate "
                          f"--out ... --snapshot-interval DT)")
    try:
        run = xr.load_dataset(path)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"RUN={raw!r} cannot be read as netCDF ({exc})") from None
    try:
        load_snapshots(run)
    except SnapshotsMissing as exc:
        raise ConfigError(f"RUN={raw!r}: {exc}") from None
    return run


def _cmd_plot(args):
    """One snapshot as a PNG (--time, --out) or every snapshot as a GIF (--animate)."""
    from .particle_plots import FIELDS

    if args.field not in FIELDS:
        raise ConfigError(f"--field={args.field!r} is not allowed; choose one of {list(FIELDS)}")
    if (args.out is None) == (args.animate is None):
        raise ConfigError("give either --out F.png (one snapshot, with --time) or --animate "
                          "OUT.gif (every snapshot)")
    if args.animate is not None:
        if Path(args.animate).suffix.lower() == ".mp4":
            raise ConfigError(f"--animate={args.animate!r}: MP4 needs an ffmpeg encoder, which "
                              f"is not a dependency; write a .gif (pillow) or open the VTUs of "
                              f"`mpsflow export --vtk` in ParaView")
        if args.time is not None:
            raise ConfigError(f"--time={args.time!r} draws one snapshot (with --out); "
                              f"--animate draws all of them")
        if not (args.fps > 0 and args.fps <= 100):
            raise ConfigError(f"--fps={args.fps!r} must lie in (0, 100] frames per second")
        target = _check_new_file(args.animate, "--animate", (".gif",))
    else:
        if args.time is None:
            raise ConfigError("--time T (s) is required with --out: the snapshot to draw")
        target = _check_new_file(args.out, "--out", (".png",))
    run = _open_snapshots(args.run)
    from .particle_plots import animate, plot_snapshot
    from .snapshots import snapshot_index

    if args.animate is not None:
        print(animate(run, args.field, target, fps=args.fps, progress=not args.quiet))
        return 0
    try:
        i = snapshot_index(run, args.time)
    except ValueError as exc:
        raise ConfigError(f"--{exc}") from None
    t = float(run["snapshot_time"].values[i])
    if abs(t - args.time) > 1e-9 * max(1.0, abs(t)) and not args.quiet:
        print(f"[mpsflow] drawing the snapshot at t = {t:g} s, the nearest to --time="
              f"{args.time:g}", file=sys.stderr)
    print(plot_snapshot(run, args.field, t, target))
    return 0


def _cmd_export(args):
    """The snapshots of a run as VTU files + a PVD time series (paraview.export_vtk)."""
    out = Path(args.vtk)
    _check_writable_place(out, args.vtk, "--vtk")
    run = _open_snapshots(args.run)
    from .paraview import export_vtk

    pvd = export_vtk(run, out, stem=Path(args.run).stem)
    print(f"{pvd} ({run.sizes['snapshot_time']} snapshots)")
    return 0


#: the fields of ``particle_plots.FIELDS`` (not imported here: it loads matplotlib)
PLOT_FIELDS = ("pressure", "speed", "vx", "pnd", "pressure_deviation", "vx_ratio")


def _add_particle_commands(sub, error):
    pl = sub.add_parser("plot", help="draw the particles of a run's snapshots coloured by a "
                                     "field (PNG), or animate them (GIF)")
    pl.error = error
    pl.add_argument("run", metavar="RUN", help="a run file with particle snapshots "
                                               "(`mpsflow simulate ... --snapshot-interval DT`)")
    pl.add_argument("--field", required=True,
                    help=f"colour of the fluid particles: {', '.join(PLOT_FIELDS)} (units on "
                         f"the colour bar)")
    pl.add_argument("--time", type=float, default=None,
                    help="time of the snapshot to draw (s; the nearest snapshot within the run)")
    pl.add_argument("--out", default=None, help="PNG file to write (with --time)")
    pl.add_argument("--animate", default=None, metavar="OUT.gif",
                    help="write a GIF of every snapshot instead")
    pl.add_argument("--fps", type=float, default=10.0, help="frames per second of --animate")
    pl.add_argument("--quiet", action="store_true", help="no progress messages")
    pl.set_defaults(func=_cmd_plot)
    ex = sub.add_parser("export", help="write a run's snapshots for ParaView (VTU + PVD)")
    ex.error = error
    ex.add_argument("run", metavar="RUN", help="a run file with particle snapshots")
    ex.add_argument("--vtk", required=True, metavar="DIR",
                    help="directory for RUN-stem_NNNNN.vtu and RUN-stem.pvd (open the PVD)")
    ex.set_defaults(func=_cmd_export)


def _case_help(case):
    own = "".join(f", --set {p.name}=... ({p.doc}, default {p.default:g})"
                  for p in case.parameters)
    d = case.defaults
    angle = f"angle {d['angle']:g} deg, " if "angle" in d else ""
    return (f"{case.name} ({case.title}: {angle}spacing {d['spacing']:g} m, t_end "
            f"{d['t_end']:g} s{own})")


def make_parser():
    p = _Parser(prog="mpsflow", description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action=_VersionAction,
                   help="print the package version and git commit, and exit")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="run one case and write its netCDF profile file")
    s.error = p.error
    s.add_argument("--case", required=True, choices=cases.names(), metavar="CASE",
                   help="the flow: " + "; ".join(_case_help(c) for c in cases.CASES.values()))
    s.add_argument("--angle", type=float, default=None,
                   help="inclination in degrees (the inclined cases; default: the case's)")
    s.add_argument("--spacing", type=float, default=None,
                   help="particle spacing l0 in m (default: the case's)")
    s.add_argument("--t-end", type=float, default=None,
                   help="simulated time in s (default: the case's)")
    s.add_argument("--output-interval", type=float, default=None,
                   help="output interval in s (default: the case's)")
    s.add_argument("--preset", default="paper", choices=sorted(PRESETS),
                   help="named scheme: 'paper' (default, the paper's lineage) or 'consistent' "
                        "(does not damp, docs/damping.md); --set options apply on top")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="any run or scheme option (see `mpsflow options`); repeatable")
    s.add_argument("--threads", type=int, default=1,
                   help="numba threads (default 1: the paper's cases are too small to gain from "
                        "more; use 2+ for boxes of tens of thousands of particles)")
    s.add_argument("--quiet", action="store_true", help="no progress messages")
    s.add_argument("--checkpoint-interval", type=float, default=None, metavar="DT",
                   help="write a checkpoint beside --out every DT simulated seconds (a whole "
                        "multiple of the output interval; the last two are kept, all removed "
                        "when the run file is written; 0: off)")
    s.add_argument("--checkpoint-every-s", type=float, default=None, metavar="S",
                   help="write a checkpoint at the first output S wall-clock seconds after the "
                        "last one (or the start): a run shorter than S writes none; 0: off)")
    s.add_argument("--resume", action="store_true",
                   help="continue from the newest checkpoint of --out if there is one (its "
                        "options must be the command's; t_end may be longer), else start at "
                        "t = 0; the result is bitwise the uninterrupted run's")
    s.add_argument("--out", required=True, help="output .nc file (written atomically)")
    _add_snapshot_argument(s)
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
    _add_compare_reference(sub, p.error)
    _add_particle_commands(sub, p.error)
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
