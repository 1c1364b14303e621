import contextlib
import subprocess
import sys

from mpsflow import compile_lock as cl
from mpsflow import solver
from mpsflow.scheme import RunParams, Scheme

_PROBE = """
import fcntl, os, sys
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)
try:
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    print("free")
except BlockingIOError:
    print("held")
"""


def _probe():
    out = subprocess.run([sys.executable, "-c", _PROBE, cl.lock_path()], capture_output=True,
                         text=True, check=True)
    return out.stdout.strip()


def test_the_lock_excludes_other_processes_and_nests_within_one():
    assert _probe() == "free"
    with cl.compile_lock():
        assert _probe() == "held"
        with cl.compile_lock():  # re-entrant: a second flock here would deadlock
            assert _probe() == "held"
        assert _probe() == "held"
    assert _probe() == "free"


def test_a_run_holds_the_lock_for_its_set_up_and_first_step_only(monkeypatch):
    events, sims = [], []

    @contextlib.contextmanager
    def recording_lock():
        events.append(("enter", sims[0].step_count if sims else None))
        yield
        events.append(("exit", sims[0].step_count if sims else None))

    monkeypatch.setattr(solver, "compile_lock", recording_lock)
    sims.append(solver.Simulation(RunParams(case="poiseuille", spacing=1e-3), Scheme()))
    sims[0].run(t_end=0.02, output_interval=0.01)
    assert sims[0].step_count > 2
    # the set-up (before any step), then the initial record and step 1, released after it
    assert events == [("enter", None), ("exit", None), ("enter", 0), ("exit", 1)]


def test_a_lock_file_that_cannot_be_made_leaves_the_lock_a_no_op(monkeypatch, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setattr(cl, "lock_path", lambda: str(blocker / "sub" / "x.lock"))
    ran = []
    with cl.compile_lock():
        ran.append(True)
    assert ran == [True] and not (blocker.parent / "sub").exists()
