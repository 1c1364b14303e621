"""The study on a real (one-node, localhost) SLURM cluster through snakemake's executor plugin.

The module brings up munged + slurmctld + slurmd with tests/integration/slurm/start.sh (Debian's
slurm-wlm 22.05, no accounting, no slurmdbd), runs the quick config once locally and once with
``--executor slurm --workflow-profile workflow/profiles/slurm``, and checks that

* every simulation was a SLURM job (the plugin's submission lines, and slurmctld's own record of
  each job: COMPLETED, exit 0, in the run's working directory, with its log file), and
* every netCDF output of the SLURM run is byte-identical, variable by variable, to the local
  run's (except the measured times ``wall_time_s``, ``first_step_s``, ``particle_steps_per_s``
  and the provenance ``run_git_commit``, ``run_host``);

and that a simulation that fails inside its SLURM job makes snakemake exit non-zero naming the
rule.  The cluster is stopped by PID and /etc/slurm restored whatever happens.

Skipped (with the reason) when not root, without apt-get (and no SLURM installed), or with
MPSFLOW_SKIP_SLURM=1.  Every external call runs under ``timeout -k``: the plugin can hang
forever on a cluster it cannot query.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slurm

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = REPO / "tests" / "integration" / "slurm"
SNAKEFILE = REPO / "Snakefile"
QUICK = REPO / "config" / "quick.yaml"
PROFILE = REPO / "workflow" / "profiles" / "slurm"
ETC_CONF = Path("/etc/slurm/slurm.conf")
MARKER = "# written by mpsflow tests/integration/slurm/start.sh, state dir: "

# Not results of the model: a measured time, and the provenance of the source tree (which gains
# "-dirty" if a tracked file is edited between the two runs).  Everything else must be identical.
NOT_COMPARED = {"wall_time_s", "first_step_s", "particle_steps_per_s", "run_git_commit",
                "run_host"}

# Poll fast on the test cluster (the profile's 40 s suits a real cluster): the plugin checks
# INIT seconds after a submission, then waits 10 s longer after each poll that finds nothing
# finished, and INIT again after one that does.  A job here takes ~5-9 s (mostly snakemake's own
# start-up inside the job): 5 s for the study's waves of jobs (the SLURM run then takes 95-120 s on
# 2 cores), 2 s for the single failing job (seen at ~14 s, run over in ~40 s).  MinJobAge (300 s) stays >= 3 x INIT, so the
# plugin keeps using squeue.
def _slurm_test_flags(init_seconds):
    return [
        "--slurm-init-seconds-before-status-checks", str(init_seconds),
        "--slurm-keep-successful-logs",
        "--slurm-status-command", "squeue",
    ]


# Places outside the temporary folder that a SLURM/munge start could write to.
WATCHED = [
    Path("/etc/slurm"), Path("/etc/munge"), Path("/run/munge"), Path("/var/run/munge"),
    Path("/var/lib/munge"), Path("/var/log/munge"), Path("/var/spool/slurmd"),
    Path("/var/spool/slurmctld"), Path("/var/spool/slurm"), Path("/var/lib/slurm"),
    Path("/var/log/slurm"), Path("/run/slurm"), Path("/var/run/slurm"),
]


def _skip_reason() -> str | None:
    if os.environ.get("MPSFLOW_SKIP_SLURM") == "1":
        return "MPSFLOW_SKIP_SLURM=1"
    if not sys.platform.startswith("linux"):
        return "the local SLURM cluster needs Linux"
    if os.geteuid() != 0:
        return "the local SLURM cluster needs root (apt-get install, daemons, /etc/slurm/slurm.conf)"
    if shutil.which("slurmctld") is None and shutil.which("apt-get") is None:
        return "SLURM is not installed and there is no apt-get to install it"
    if shutil.which("timeout") is None:
        return "coreutils 'timeout' is missing"
    missing = [str(p.relative_to(REPO)) for p in (SNAKEFILE, QUICK, PROFILE / "config.yaml") if not p.exists()]
    if missing:
        return f"the pipeline is not there yet: missing {', '.join(missing)}"
    return None


_REASON = _skip_reason()
if _REASON:
    pytestmark = [pytest.mark.slurm, pytest.mark.skip(reason=_REASON)]


def _run(cmd, *, timeout_s, log=None, env=None, cwd=None, check=False):
    """Run ``cmd`` under ``timeout -k 10 timeout_s``; output to ``log`` (or captured)."""
    full = ["timeout", "-k", "10", str(timeout_s), *map(str, cmd)]
    t0 = time.monotonic()
    if log is not None:
        with open(log, "w") as fh:
            proc = subprocess.run(full, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                  env=env, cwd=cwd, timeout=timeout_s + 30)
        out = Path(log).read_text(errors="replace")
    else:
        proc = subprocess.run(full, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              stdin=subprocess.DEVNULL, env=env, cwd=cwd, timeout=timeout_s + 30)
        out = proc.stdout
    elapsed = time.monotonic() - t0
    if proc.returncode == 124:
        pytest.fail(f"timed out after {timeout_s} s: {' '.join(full)}\n{out[-4000:]}")
    if check and proc.returncode != 0:
        pytest.fail(f"exit {proc.returncode}: {' '.join(full)}\n{out[-4000:]}")
    return proc.returncode, out, elapsed


def _snapshot():
    """Names, sizes and contents of the files in WATCHED (what the cluster must leave as found)."""
    snap = {}
    for top in WATCHED:
        if not top.exists():
            continue
        for p in [top, *sorted(top.rglob("*"))]:
            try:
                st = p.lstat()
            except OSError:
                continue
            data = p.read_bytes() if p.is_file() and st.st_size < 1_000_000 and os.access(p, os.R_OK) else b""
            snap[str(p)] = (st.st_mode, st.st_size, data)
    return snap


def _stop_stale_cluster():
    """A killed earlier test can leave its cluster running: stop it from the state it recorded."""
    if not ETC_CONF.is_file():
        return
    first = ETC_CONF.read_text(errors="replace").splitlines()[:1]
    if first and first[0].startswith(MARKER):
        state = Path(first[0][len(MARKER):].strip())
        if (state / "cluster.env").is_file():
            _run(["bash", SCRIPTS / "stop.sh", state], timeout_s=60)


def _env(extra_path=None):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SNAKEMAKE_PROFILE", "SLURM_"))}
    env["PYTHONUNBUFFERED"] = "1"
    path = env.get("PATH", "")
    py_bin = str(Path(sys.executable).parent)
    env["PATH"] = os.pathsep.join([*([str(extra_path)] if extra_path else []), py_bin, path])
    return env


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    if (shutil.which("slurmctld") is None or shutil.which("munged") is None
            or _run([sys.executable, "-c", "import snakemake_executor_plugin_slurm"], timeout_s=60)[0] != 0):
        rc, out, _ = _run(["bash", SCRIPTS / "install.sh"], timeout_s=900,
                          env={**os.environ, "PYTHON": sys.executable})
        if rc != 0:
            pytest.fail(f"install.sh failed (exit {rc}):\n{out[-4000:]}")
    _stop_stale_cluster()
    before = _snapshot()
    state = tmp_path_factory.mktemp("slurm-cluster")
    t0 = time.monotonic()
    rc, out, _ = _run(["bash", SCRIPTS / "start.sh", state], timeout_s=120)
    info = {}
    try:
        if rc != 0:
            pytest.fail(f"start.sh failed (exit {rc}):\n{out[-4000:]}")
        for line in (state / "cluster.env").read_text().splitlines():
            key, _, value = line.partition("=")
            info[key] = value
        info["start_seconds"] = time.monotonic() - t0
        yield info
    finally:
        rc_stop, out_stop, _ = _run(["bash", SCRIPTS / "stop.sh", state], timeout_s=120)
        for name in ("SLURMD_PID", "SLURMCTLD_PID", "MUNGED_PID"):
            pid = info.get(name)
            if pid and Path(f"/proc/{pid}").exists():
                comm = Path(f"/proc/{pid}/comm").read_text().strip()
                assert comm not in ("slurmd", "slurmctld", "munged"), f"{comm} ({pid}) still running"
        assert rc_stop == 0, f"stop.sh failed:\n{out_stop}"
        after = _snapshot()
        changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
        assert not changed, f"files outside the temporary folder changed: {changed}"


def _snakemake(workdir, *extra, log, env, timeout_s=600):
    cmd = [sys.executable, "-m", "snakemake", "-s", SNAKEFILE, "-d", workdir,
           "--configfile", QUICK, *extra]
    return _run(cmd, timeout_s=timeout_s, log=log, env=env)


@pytest.fixture(scope="module")
def local_reference(cluster, tmp_path_factory):
    """The reference: the quick config with the local executor, started in the background as soon
    as the cluster is up, so that it overlaps the failing-run test (one tiny SLURM job) rather than
    competing for the two cores with the SLURM study.  Call the returned function to wait for it:
    it gives (working directory, exit status, log path)."""
    wd = tmp_path_factory.mktemp("local-run")
    log = wd.parent / (wd.name + ".log")
    cmd = ["timeout", "-k", "10", "600", sys.executable, "-m", "snakemake", "-s", SNAKEFILE,
           "-d", wd, "--configfile", QUICK, "--cores", "2"]
    fh = open(log, "w")
    proc = subprocess.Popen(list(map(str, cmd)), stdout=fh, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, env=_env())

    def wait():
        rc = proc.wait(timeout=660)
        fh.flush()
        return wd, rc, log

    try:
        yield wait
    finally:
        if proc.poll() is None:  # SIGTERM to `timeout`, which passes it on and SIGKILLs after 10 s
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        fh.close()


def _rule_of_jobs(log_text):
    """snakemake job id -> rule name, from the job headers of its log."""
    jobs = {}
    for m in re.finditer(r"^(local)?rule (\w+):\n(?:    .*\n)*?    jobid: (\d+)$", log_text, re.M):
        jobs[int(m.group(3))] = (m.group(2), bool(m.group(1)))
    return jobs


def _submissions(log_text):
    """snakemake job id -> (SLURM job id, SLURM log path), from the plugin's submission lines."""
    pat = r"^Job (\d+) has been submitted with SLURM jobid (\d+) \(log: (.+)\)\.$"
    return {int(j): (s, Path(p)) for j, s, p in re.findall(pat, log_text, re.M)}


def _scontrol_job(jobid):
    rc, out, _ = _run(["scontrol", "-o", "show", "job", jobid], timeout_s=30)
    assert rc == 0, f"slurmctld has no record of job {jobid}: {out}"
    return dict(tok.split("=", 1) for tok in out.split() if "=" in tok)


def _assert_same_variable(a, b, where):
    assert a.dims == b.dims and a.shape == b.shape, f"{where}: dims {a.dims}{a.shape} vs {b.dims}{b.shape}"
    x, y = np.asarray(a.values), np.asarray(b.values)
    assert x.dtype == y.dtype, f"{where}: dtype {x.dtype} vs {y.dtype}"
    if x.dtype.kind == "O":
        assert x.tolist() == y.tolist(), f"{where}: values differ"
    else:
        assert x.tobytes() == y.tobytes(), f"{where}: not bitwise equal"


FAILING_MPSFLOW = """#!/bin/sh
echo "mpsflow stand-in: this simulation fails on purpose (SLURM failure test)" >&2
exit 3
"""


def test_failing_simulation_fails_the_slurm_run(cluster, local_reference, tmp_path):
    # (local_reference only starts the reference run now, to overlap this test.)
    # Cheapest failure inside a SLURM job that leaves the real rules untouched: a PATH entry whose
    # `mpsflow` exits 3, so the real `simulate` rule's shell command fails on the compute node
    # (sbatch --export=ALL hands the PATH to the job).  One target: one job.
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake = bindir / "mpsflow"
    fake.write_text(FAILING_MPSFLOW)
    fake.chmod(0o755)
    wd = tmp_path / "failing-run"
    wd.mkdir()
    target = "results/runs/poiseuille/angle5/dx0.001.nc"
    rc, out, elapsed = _snakemake(wd, "--executor", "slurm", "--workflow-profile", PROFILE,
                                  *_slurm_test_flags(2), target, log=tmp_path / "failing-run.log",
                                  env=_env(extra_path=bindir), timeout_s=300)
    print(f"failing SLURM run: exit {rc} after {elapsed:.1f} s")
    assert rc != 0, f"the SLURM run did not fail:\n{out[-4000:]}"
    assert "Error in rule simulate:" in out, out[-4000:]
    subs = _submissions(out)
    assert len(subs) == 1, subs
    (slurm_id, _), = subs.values()
    assert f"SLURM-job '{slurm_id}' failed" in out, out[-4000:]
    rec = _scontrol_job(slurm_id)
    assert rec.get("JobState") == "FAILED", rec.get("JobState")
    assert not (wd / target).exists()
    sim_log = wd / "logs" / "simulate" / "poiseuille" / "angle5" / "dx0.001.log"
    assert "fails on purpose" in sim_log.read_text(), sim_log


def test_quick_study_on_slurm_equals_local_run(cluster, local_reference, tmp_path):
    import xarray as xr

    wd = tmp_path / "slurm-run"
    wd.mkdir()
    log = tmp_path / "slurm-run.log"
    rc, out, slurm_s = _snakemake(wd, "--executor", "slurm", "--workflow-profile", PROFILE,
                                  *_slurm_test_flags(5), log=log, env=_env())
    print(f"cluster start {cluster['start_seconds']:.1f} s, SLURM run {slurm_s:.1f} s")
    assert rc == 0, f"SLURM run failed (exit {rc}):\n{out[-6000:]}"
    local_wd, local_rc, local_log = local_reference()
    assert local_rc == 0, f"local run failed (exit {local_rc}):\n{local_log.read_text()[-4000:]}"

    # Every simulation of the local run ...
    local_sims = sorted(p.relative_to(local_wd) for p in (local_wd / "results" / "runs").rglob("*.nc"))
    assert local_sims, "the local run produced no simulation"
    # ... was a SLURM job: submitted by the plugin, never run locally ...
    rules = _rule_of_jobs(out)
    subs = _submissions(out)
    sim_jobs = sorted(j for j, (rule, _) in rules.items() if rule == "simulate")
    assert len(sim_jobs) == len(local_sims), f"{len(sim_jobs)} simulate jobs for {len(local_sims)} runs"
    assert not [j for j in sim_jobs if rules[j][1]], "a simulate job ran as a local rule"
    not_submitted = [j for j in sim_jobs if j not in subs]
    assert not not_submitted, f"simulate jobs {not_submitted} were not submitted to SLURM"
    remote = [j for j, (_, is_local) in rules.items() if not is_local]
    assert sorted(subs) == sorted(remote), "every non-local rule's job is one SLURM submission"
    # ... and slurmctld itself recorded each as finished with exit 0 in this working directory.
    for j in sim_jobs:
        slurm_id, slurm_log = subs[j]
        rec = _scontrol_job(slurm_id)
        assert rec.get("JobState") == "COMPLETED", f"SLURM job {slurm_id}: {rec.get('JobState')}"
        assert rec.get("ExitCode") == "0:0", f"SLURM job {slurm_id}: exit {rec.get('ExitCode')}"
        assert Path(rec["WorkDir"]).resolve() == wd.resolve(), rec.get("WorkDir")
        assert "rule_simulate" in rec.get("Comment", ""), rec.get("Comment")
        assert slurm_log.is_file() and "rule_simulate" in slurm_log.parts, slurm_log
        assert "simulate" in slurm_log.read_text(errors="replace")

    # Outputs: the same files, every data variable and coordinate byte-identical.
    local_nc = sorted(p.relative_to(local_wd) for p in (local_wd / "results").rglob("*.nc"))
    slurm_nc = sorted(p.relative_to(wd) for p in (wd / "results").rglob("*.nc"))
    assert slurm_nc == local_nc
    compared = 0
    for rel in local_nc:
        with xr.open_dataset(local_wd / rel) as a, xr.open_dataset(wd / rel) as b:
            assert set(a.data_vars) == set(b.data_vars), rel
            assert set(a.coords) == set(b.coords), rel
            for name in sorted(set(a.variables) - NOT_COMPARED):
                _assert_same_variable(a[name].variable, b[name].variable, f"{rel}:{name}")
                compared += 1
    assert compared > 0
    print(f"{len(sim_jobs)} simulations as SLURM jobs {[subs[j][0] for j in sim_jobs]}; "
          f"{len(local_nc)} netCDF files, {compared} variables byte-identical "
          f"(excluded: {sorted(NOT_COMPARED)})")
