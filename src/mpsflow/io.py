"""netCDF output with CF-style attributes and provenance, written atomically."""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import subprocess
import tempfile
from pathlib import Path

import xarray as xr

from . import __version__


#: Files the system itself writes into the checkout; their changes do not make it "-dirty".
_OWN_OUTPUTS = ("docs/results", "benchmarks/results.csv", "benchmarks/ppe_iterations.csv")


def git_commit(path: str | os.PathLike | None = None) -> str:
    """The git commit of the source tree, ``-dirty`` where a tracked file other than
    ``_OWN_OUTPUTS`` has uncommitted changes (``unknown`` outside a checkout)."""
    here = Path(path) if path else Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if out.returncode == 0:
            dirty = subprocess.run(
                ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "--",
                 ":(top)", *(f":(top,exclude){p}" for p in _OWN_OUTPUTS)],
                capture_output=True, text=True, timeout=5,
            ).stdout.strip()
            return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return "unknown"


def host_description() -> str:
    """The processor a run's timings were measured on, e.g. ``AMD EPYC (family 23, model 49),
    2 logical CPUs, Linux x86_64``: the ``wall_time_s`` of two runs compare only on one host
    (docs/reliability.md has the same code at 1.6x the cost per particle-step on two hosts)."""
    first = {}  # the first processor's block of /proc/cpuinfo (Linux); the others repeat it
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if not line.strip():
                    break
                key, _, val = line.partition(":")
                first[key.strip()] = val.strip()
    except OSError:
        pass
    model = first.get("model name") or platform.processor() or "unknown processor"
    ident = (f" (family {first['cpu family']}, model {first['model']})"
             if "cpu family" in first and "model" in first else "")
    return (f"{model}{ident}, {os.cpu_count()} logical CPUs, "
            f"{platform.system()} {platform.machine()}")


def provenance(config: dict | None = None) -> dict:
    """Global attributes every mpsflow file carries (version, commit, creation time, config)."""
    attrs = {
        "Conventions": "CF-1.10",
        "source": f"mpsflow {__version__}",
        "mpsflow_version": __version__,
        "git_commit": git_commit(),
        "date_created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "references": "Motezuki F.K., Cheng L.Y., An experiment on the numerical damping of the MPS method",
    }
    if config is not None:
        attrs["config"] = json.dumps(config, sort_keys=True)
    return attrs


def atomic_write(path: str | os.PathLike, write) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, fsync it, give it the usual
    permissions (mkstemp makes it 0600) and rename it into place; on any failure remove it.

    A killed writer leaves at most a ``.tmp`` file, never a file at ``path`` that looks finished.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_netcdf_atomic(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write ``ds`` to ``path`` atomically (see ``atomic_write``)."""
    return atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4"))


def write_text_atomic(text: str, path: str | os.PathLike) -> Path:
    """Atomic counterpart of ``Path.write_text`` (tables, JSON)."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def load_datasets(paths) -> list[xr.Dataset]:
    """Open each netCDF file, load it into memory and close it (collect steps read many)."""
    out = []
    for path in paths:
        with xr.open_dataset(path) as ds:
            out.append(ds.load())
    return out
