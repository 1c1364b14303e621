"""Sweep-time benchmark (issue 4, mode 2): wall time of `snakemake -j2` for a config.

Runs the workflow from a fresh output directory twice: first with an empty numba cache (cold:
every compiled function is built once, then loaded from the cache by later jobs), then, again
from fresh outputs, with the cache filled (warm).  Prints both and writes
benchmarks/out/sweep.json.  The full paper study takes 9-13 minutes per pass on this 2-core
machine (docs/reliability.md has the measured sweeps):

    python benchmarks/bench_sweep.py                        # config.yaml, cold + warm
    python benchmarks/bench_sweep.py --configfile config/quick.yaml
    python benchmarks/bench_sweep.py --only cold
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(workdir: Path, configfile: Path, cache: Path, jobs: int) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    t0 = time.perf_counter()
    subprocess.run(["snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "--configfile",
                    str(configfile), f"-j{jobs}", "--quiet"], check=True, env=env)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--configfile", default=str(ROOT / "config.yaml"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", choices=["cold", "warm"], default=None)
    a = ap.parse_args()
    cfg = Path(a.configfile).resolve()
    out = {"configfile": str(cfg), "jobs": a.jobs}
    with tempfile.TemporaryDirectory(prefix="mpsflow-sweep-") as tmp:
        tmp = Path(tmp)
        cache = tmp / "numba-cache"
        for mode in ("cold", "warm"):
            if a.only and mode != a.only:
                continue
            work = tmp / mode
            if mode == "cold" and cache.exists():
                shutil.rmtree(cache)
            out[f"{mode}_s"] = run(work, cfg, cache, a.jobs)
            print(f"{mode}: snakemake -j{a.jobs} took {out[f'{mode}_s']:.1f} s "
                  f"(numba cache {'empty' if mode == 'cold' else 'filled'})", flush=True)
            if mode == "cold":
                t0 = time.perf_counter()
                subprocess.run(["snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(work),
                                "--configfile", str(cfg), f"-j{a.jobs}", "--quiet"], check=True)
                out["nothing_to_do_s"] = time.perf_counter() - t0
                print(f"rerun with nothing to do: {out['nothing_to_do_s']:.1f} s")
    dest = ROOT / "benchmarks" / "out"
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "sweep.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
