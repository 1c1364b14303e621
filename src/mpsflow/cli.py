"""Command line: ``mpsflow simulate --case poiseuille --angle 5 --spacing 0.0005 --out run.nc``.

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
    from .io import write_netcdf_atomic
    from .solver import Simulation, SimulationError

    sim = Simulation(params, scheme, progress=not args.quiet)
    try:
        rec = sim.run()
    except SimulationError as exc:
        print(f"mpsflow: simulation failed: {exc}", file=sys.stderr)
        return 3
    try:
        write_netcdf_atomic(rec.to_dataset(sim), out)
    except OSError as exc:
        print(f"mpsflow: error: could not write --out={args.out!r}: {exc}; no file was left "
              f"there", file=sys.stderr)
        return 1
    st = sim.stats()
    if not args.quiet:
        print(f"[mpsflow] wrote {out}: {st['steps']} steps, {st['wall_time_s']:.1f} s, "
              f"{st.get('particle_steps_per_s', 0) / 1e6:.2f} M particle-steps/s, "
              f"PPE iterations mean {st['ppe_iterations_mean']:.1f}", file=sys.stderr)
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
    p = _Parser(prog="mpsflow", description=__doc__.split("\n")[0])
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
