"""mpsflow.io: the provenance a file records (here: the commit and whether it is dirty)."""
import shutil
import subprocess

import pytest

from mpsflow.io import git_commit


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_the_systems_own_outputs_do_not_make_the_checkout_dirty(tmp_path):
    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    (tmp_path / "src").mkdir()
    (tmp_path / "docs" / "results").mkdir(parents=True)
    (tmp_path / "benchmarks").mkdir()
    own = ("docs/results/t.csv", "benchmarks/results.csv", "benchmarks/ppe_iterations.csv")
    for rel in ("src/a.py", *own):
        (tmp_path / rel).write_text("1\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x")
    clean = git_commit(tmp_path / "src")
    assert len(clean) == 40 and not clean.endswith("-dirty")
    for rel in own:
        (tmp_path / rel).write_text("2\n")
    assert git_commit(tmp_path / "src") == clean
    (tmp_path / "src/a.py").write_text("2\n")
    assert git_commit(tmp_path / "src") == clean + "-dirty"
