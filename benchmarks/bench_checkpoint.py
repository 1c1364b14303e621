"""Kill a run at a random simulated time, resume it, and compare with the uninterrupted run
(``docs/reliability.md``, "Killed runs resume"); and the cost of checkpointing.

    python benchmarks/bench_checkpoint.py --spacing 0.0005 --angle 5          # kill in [1, 4] s
    python benchmarks/bench_checkpoint.py --spacing 0.0002 --t-end 2 --cost-only --every-s 60

Each run is one ``mpsflow simulate`` subprocess (``NUMBA_NUM_THREADS=1``, as in the pipeline);
the uninterrupted run writes no checkpoint.  The killed run checkpoints every
``--checkpoint-interval`` simulated seconds and gets SIGKILL once its simulated time has passed
a time drawn uniformly from ``--kill-between`` (estimated from its newest checkpoints' wall
clock); the resumed run takes the same command with ``--resume``.  Prints, per variable, whether
the resumed run file is bitwise the uninterrupted one's, the simulated seconds redone, and the
wall times.
"""
from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
VOLATILE = {"date_created", "wall_time_s", "first_step_s", "particle_steps_per_s",
            "phase_seconds", "git_commit"}


def _env():
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    return env


def _cmd(a, out, *extra):
    return [sys.executable, "-m", "mpsflow", "simulate", "--case", a.case, "--angle",
            str(a.angle), "--spacing", str(a.spacing), "--t-end", str(a.t_end),
            "--out", str(out), *extra]


def _run(cmd):
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=_env(), capture_output=True, text=True)
    if res.returncode:
        sys.exit(f"failed ({res.returncode}): {' '.join(cmd)}\n{res.stderr}")
    return time.perf_counter() - t0, res.stderr


def compare(a: xr.Dataset, b: xr.Dataset) -> bool:
    same = True
    for name in list(a.data_vars) + list(a.coords):
        x, y = a[name].values, b[name].values
        eq = x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
        diff = 0.0 if eq else float(np.nanmax(np.abs(x.astype(float) - y.astype(float))))
        print(f"  {name:15s} {str(x.shape):12s} {'bitwise equal' if eq else f'DIFFERS by {diff:.3g}'}")
        same &= eq
    attrs = [k for k in a.attrs if k not in VOLATILE and not np.array_equal(a.attrs[k], b.attrs.get(k))]
    print(f"  attributes     {len(a.attrs)} of which {len(VOLATILE & set(a.attrs))} measured times; "
          f"others differing: {attrs or 'none'}")
    return same and not attrs


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--case", default="poiseuille")
    p.add_argument("--angle", type=float, default=5.0)
    p.add_argument("--spacing", type=float, default=0.0005)
    p.add_argument("--t-end", type=float, default=5.0)
    p.add_argument("--checkpoint-interval", type=float, default=0.5)
    p.add_argument("--kill-between", type=float, nargs=2, default=(1.0, 4.0))
    p.add_argument("--every-s", type=float, default=60.0,
                   help="--checkpoint-every-s of the cost run (the pipeline's default)")
    p.add_argument("--cost-only", action="store_true")
    p.add_argument("--dir", default="/tmp/mpsflow-bench-checkpoint")
    p.add_argument("--seed", type=int, default=None)
    a = p.parse_args(argv)
    d = Path(a.dir)
    d.mkdir(parents=True, exist_ok=True)
    for f in d.glob("*"):
        f.unlink()
    from mpsflow import checkpoint

    ref = d / "ref.nc"
    w_ref, _ = _run(_cmd(a, ref, "--quiet"))
    print(f"uninterrupted, no checkpoints: {w_ref:.1f} s wall")
    w_ck, err = _run(_cmd(a, d / "cost.nc", "--checkpoint-every-s", str(a.every_s)))
    print(f"with --checkpoint-every-s {a.every_s:g}: {w_ck:.1f} s wall; "
          f"{[ln for ln in err.splitlines() if 'checkpoints written' in ln] or 'no checkpoint written'}")
    if a.cost_only:
        return 0
    rng = random.Random(a.seed)
    t_kill = rng.uniform(*a.kill_between)
    out = d / "killed.nc"
    proc = subprocess.Popen(_cmd(a, out, "--quiet", "--checkpoint-interval",
                                 str(a.checkpoint_interval)), env=_env(), start_new_session=True)
    seen = {}  # checkpoint time -> wall clock it appeared
    while True:
        now = time.perf_counter()
        for k, q in checkpoint.paths(out):
            seen.setdefault(k * 0.01, now)  # the default output interval, 0.01 s
        if proc.poll() is not None:
            sys.exit("the run finished before the kill")
        if len(seen) >= 2:
            (t1, w1), (t2, w2) = sorted(seen.items())[-2:]
            rate = (w2 - w1) / (t2 - t1)  # wall s per simulated s
            if t2 + (now - w2) / rate >= t_kill:
                break
        time.sleep(0.01)
    t_est = t2 + (now - w2) / rate
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    left = checkpoint.paths(out)
    newest = max(k for k, _ in left) * 0.01
    print(f"SIGKILL at about t = {t_est:.3f} s (drawn: {t_kill:.3f} s); checkpoints left: "
          f"{[q.name for _, q in left]}; run file present: {out.exists()}")
    w_res, err = _run(_cmd(a, out, "--resume", "--checkpoint-interval",
                           str(a.checkpoint_interval)))
    print(f"resumed: {w_res:.1f} s wall; "
          f"{[ln for ln in err.splitlines() if 'resuming' in ln]}")
    print(f"simulated seconds redone: {t_est - newest:.3f} (kill at {t_est:.3f}, checkpoint "
          f"{newest:g}); without checkpoints: {t_est:.3f}")
    with xr.open_dataset(ref) as x, xr.open_dataset(out) as y:
        same = compare(x.load(), y.load())
    print("RESULT:", "the resumed run file is the uninterrupted one's (data bitwise)" if same
          else "DIFFERENT")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
