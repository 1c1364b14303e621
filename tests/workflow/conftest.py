"""Fixtures of the workflow tests: the quick pipeline run once per session in a temporary dir."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SNAKEFILE = ROOT / "Snakefile"
QUICK = ROOT / "config" / "quick.yaml"


def snakemake(workdir, *args, configfile=QUICK, timeout=600):
    """Run the real Snakefile in ``workdir``; returns the CompletedProcess (text, both streams)."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(workdir), *args,
           "--configfile", str(configfile)]  # last: --configfile takes several values
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def solver_cli_available():
    exe = shutil.which("mpsflow")
    if exe is None:
        return False, "the `mpsflow` command is not on PATH"
    out = subprocess.run([exe, "simulate", "--help"], capture_output=True, text=True)
    if out.returncode != 0:
        return False, f"`mpsflow simulate --help` failed: {out.stderr.strip()[-300:]}"
    return True, ""


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    """Work directory holding the outputs of `snakemake -j2 --configfile config/quick.yaml`."""
    ok, why = solver_cli_available()
    if not ok:
        pytest.skip(f"solver CLI not available yet ({why}); the quick pipeline needs it")
    wd = tmp_path_factory.mktemp("quick")
    res = snakemake(wd, "-j2")
    if res.returncode != 0:
        logs = "\n".join(p.read_text()[-2000:] for p in (wd / "logs").rglob("*.log"))
        pytest.fail(f"quick pipeline failed:\n{res.stderr[-4000:]}\n--- logs ---\n{logs}")
    return wd
