"""Checkpoint and restart of a ``Simulation``: a killed run resumes where it stopped, and its run
file is bitwise the one the uninterrupted run writes.

A checkpoint is taken after an output has been recorded (the state between two output
intervals: the next interval starts with ``choose_dt``) and holds everything the later steps
read:

* the particles in their current (sorted) order: positions, velocities, pressure, kind, wall
  planes and normals, ids, PND, neighbour counts, free-surface flags, the step's work buffers;
* time, step count, and the dt controller's state (dt is chosen afresh from the particles at the
  start of each interval; the extrapolated PPE start's history ``_h1``, ``_h2`` is valid for
  ``_guess_avail`` steps of ``_guess_dt``), and the past corrections the start is projected
  onto (``_dhist``, ``_rhist``, ``_proj_state``: ``projection.py``);
* the neighbour list's reference positions (``_xref``, ``_yref``: the list was built there, so
  ``neighbours.neighbour_list`` of them gives the same list again, a pure function of its
  arguments; ``_xsort``, ``_ysort``: where the next sort by cell falls due), so the list is
  rebuilt and the particles re-sorted at the same steps as in the uninterrupted run;
* the AMG hierarchies (``linsolve.AMGSolver``) as they are, array by array, with their use
  counters: a hierarchy is set up from the matrix of the step that needed it and kept while
  its unknowns stay nearly the same particles, so it cannot be recomputed from the state of the
  checkpoint;
* the capacity of the viscous rows' groups kept from step to step (``viscosity.
  viscous_groups_eq6_kept``: their layout follows from the rows' entry counts alone, so buffers
  of the same capacity regroup to the same groups at the first step after the restart);
* the run statistics so far (PPE and viscous iterations per step, dt and sub-steps per interval,
  rebuilds, re-sorts, rejected steps, the time loop's wall time and phase times) and the
  profiles recorded so far (``profiles.ProfileRecorder``).

There is no random state to keep: the initial perturbation (``RunParams.perturbation``,
``seed``) is drawn once while the lattice is built, and the restart builds it, then replaces
it.  ``tests/test_checkpoint.py`` kills runs with SIGKILL and checks that the resumed run file
equals the uninterrupted one variable by variable, bitwise.

Format: one ``.npz`` file (numpy's zip of ``.npy`` arrays, no pickles; zip checks every
member's CRC32 as it is read, so a damaged file is refused), beside the run file:
``<out stem>.ckpt-<output index, 7 digits>.npz``.  The array ``meta`` holds a JSON object with
``format_version``, the package version, the numerics fingerprint (``jit.FINGERPRINT``), the
resolved options (``config``: ``run`` and ``scheme``, as in the run file) and the output index,
time and step count.  Written atomically (``io.atomic_write``); the last two are kept.
"""
from __future__ import annotations

import json
import sys
import time as _time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .scheme import ConfigError, RunParams, Scheme

FORMAT_VERSION = 1

#: Per-particle arrays of the Simulation (all of its particle count, in its current order).
PARTICLE_ARRAYS = ("x", "y", "u", "v", "p", "kind", "plane", "normal", "ids", "pnd", "count",
                   "surface", "_h1", "_h2", "_xref", "_yref", "_xsort", "_ysort")
#: The PPE start's projection history (``projection.py``): per particle, one column per stored
#: step, and [how many are stored, the next column].
PROJECTION_ARRAYS = ("_dhist", "_rhist", "_proj_state")
#: Scalars of the Simulation: clock, dt controller and PPE start, statistics.
SCALARS = ("time", "step_count", "_guess_avail", "_guess_dt", "substeps_max",
           "steps_rejected", "rebuilds", "resorts")
#: Per-step or per-interval statistics (lists of numbers) and their dtype.
SERIES = {"ppe_iters": np.int64, "visc_iters": np.int64, "dt_used": np.float64,
          "nsub_used": np.int64}
#: The ProfileRecorder's lists: name -> dtype (2-D for the per-layer ones).
RECORDS = {"times": np.float64, "vx": np.float64, "ymean": np.float64, "count": np.float64,
           "umax": np.float64, "ppe": np.float64, "dt": np.float64, "nsurf": np.int64}
#: Options that may differ between the checkpoint and the resumed command: the state at a
#: time does not depend on how long the run goes on afterwards.
FREE_OPTIONS = ("t_end",)


class CheckpointError(RuntimeError):
    """A checkpoint file that cannot be used: unreadable, truncated, damaged, of another format
    version or written by other numerics."""


def paths(out) -> list[tuple[int, Path]]:
    """The checkpoints of run file ``out``: (output index, path), newest first."""
    out = Path(out)
    found = []
    for p in out.parent.glob(f"{out.stem}.ckpt-*.npz"):
        tail = p.name[len(out.stem) + len(".ckpt-"):-len(".npz")]
        if tail.isdigit():
            found.append((int(tail), p))
    return sorted(found, reverse=True)


def path_for(out, k: int) -> Path:
    out = Path(out)
    return out.with_name(f"{out.stem}.ckpt-{k:07d}.npz")


def remove_all(out) -> int:
    """Remove every checkpoint of ``out`` and the temporary files of interrupted checkpoint
    writes; returns how many files went."""
    out = Path(out)
    gone = 0
    for p in [q for _, q in paths(out)] + list(out.parent.glob(f"{out.stem}.ckpt-*.npz.*.tmp")):
        try:
            p.unlink()
            gone += 1
        except FileNotFoundError:
            pass
    return gone


def config_of(params: RunParams, scheme: Scheme) -> dict:
    """The resolved options a checkpoint is matched on (the run file's ``config``)."""
    return {"run": params.to_dict(), "scheme": scheme.to_dict()}


# -- writing ---------------------------------------------------------------------------------
def _amg_state(amg, arrays: dict, meta: dict):
    """The AMGSolver's settings and hierarchies, each attribute an array, a tuple of arrays, a
    scipy sparse matrix or a plain value (TypeError for anything else: a new kind of state
    must be taken care of here, not dropped)."""
    import scipy.sparse as sp

    meta["amg"] = {k: v for k, v in vars(amg).items() if k != "hierarchies"}
    layout = []
    for i, h in enumerate(amg.hierarchies):
        attrs = {}
        for name, val in vars(h).items():
            key = f"amg{i}.{name}"
            if isinstance(val, np.ndarray):
                arrays[key] = val
                attrs[name] = "array"
            elif isinstance(val, tuple) and all(isinstance(a, np.ndarray) for a in val):
                for j, a in enumerate(val):
                    arrays[f"{key}.{j}"] = a
                attrs[name] = ["tuple", len(val)]
            elif sp.issparse(val):
                m = val.tocsr()
                arrays[f"{key}.indptr"], arrays[f"{key}.indices"] = m.indptr, m.indices
                arrays[f"{key}.data"] = m.data
                attrs[name] = ["csr", list(m.shape)]
            elif val is None or isinstance(val, (bool, int, float, str, np.generic)):
                attrs[name] = ["value", _plain(val)]
            else:
                raise TypeError(f"checkpoint: AMG hierarchy attribute {name!r} of type "
                                f"{type(val).__name__} has no checkpoint form")
        layout.append(attrs)
    meta["amg_hierarchies"] = layout


def _plain(v):
    return v.item() if isinstance(v, np.generic) else v


def state(sim, rec, k: int) -> tuple[dict, dict]:
    """(meta, arrays) of ``sim`` and its recorder ``rec`` right after output ``k``."""
    from .jit import FINGERPRINT, PARALLEL

    arrays = {name: getattr(sim, name) for name in PARTICLE_ARRAYS + PROJECTION_ARRAYS}
    for name, buf in sim._buf.items():
        arrays[f"buf.{name}"] = buf
    for name, dtype in SERIES.items():
        arrays[f"series.{name}"] = np.asarray(getattr(sim, name), dtype=dtype)
    for name, dtype in RECORDS.items():
        arrays[f"rec.{name}"] = np.asarray(getattr(rec, name), dtype=dtype)
    for name, vals in rec.extra.items():  # the case's own time series (Case.record)
        arrays[f"rec.extra.{name}"] = np.asarray(vals, dtype=np.float64)
    meta = {
        "format_version": FORMAT_VERSION,
        "mpsflow_version": __version__,
        "numerics": FINGERPRINT,
        "config": config_of(sim.params, sim.scheme),
        "output_index": int(k),
        "scalars": {name: _plain(getattr(sim, name)) for name in SCALARS},
        "vgroups": {"cap": int(sim._vgroups_cap), "kept": bool(sim._vgroups[0].size > 0),
                    "parallel": bool(PARALLEL)},
        "timers": {name: float(t) for name, t in sim.timers.items()},
        "elapsed": [_plain(v) for v in sim._elapsed(_time.perf_counter())],
        "created": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    _amg_state(sim._amg, arrays, meta)
    snaps = getattr(sim, "snapshots", None)
    meta["snapshot_interval"] = None if snaps is None else snaps.interval
    if snaps is not None:  # the particle snapshots taken so far (snapshots.py)
        arrays["snap.times"] = np.asarray(snaps.times, dtype=float)
        n = sim.x.size
        for name, vals in snaps.data.items():
            arrays[f"snap.{name}"] = np.asarray(vals, dtype=float).reshape(-1, n)
        arrays["snap.surface"] = np.asarray(snaps.surface, dtype=np.int8).reshape(-1, n)
    return meta, arrays


def write(path, sim, rec, k: int) -> Path:
    """Write the checkpoint of ``sim`` after output ``k`` to ``path``, atomically."""
    from .io import atomic_write

    meta, arrays = state(sim, rec, k)
    blob = {"meta": np.array(json.dumps(meta, sort_keys=True))}
    blob.update({name: np.ascontiguousarray(a) for name, a in arrays.items()})

    def dump(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **blob)

    return atomic_write(path, dump)


class Checkpointer:
    """Called after each output (``Simulation.run(checkpoint=...)``): writes a checkpoint of
    run file ``out`` every ``every_outputs`` outputs and/or at the first output ``every_s``
    wall-clock seconds after the last checkpoint (or the start), never at the last output (the
    run file follows at once).  Keeps the newest ``keep`` files: after each write the older
    ones go, and so do the checkpoints of an earlier run of ``out`` that this one did not
    resume from."""

    def __init__(self, out, every_outputs: int | None = None, every_s: float | None = None,
                 keep: int = 2, resumed_from: Path | None = None):
        self.out = Path(out)
        self.every_outputs = every_outputs
        self.every_s = every_s
        self.keep = keep
        self.written: list[Path] = [resumed_from] if resumed_from is not None else []
        self.last = _time.perf_counter()
        self.count = 0
        self.seconds = 0.0
        self.bytes = 0

    def due(self, k: int, n_out: int, now: float) -> bool:
        if k >= n_out:
            return False
        if self.every_outputs and k % self.every_outputs == 0:
            return True
        return bool(self.every_s) and now - self.last >= self.every_s

    def __call__(self, sim, rec, k: int, n_out: int):
        t0 = _time.perf_counter()
        if not self.due(k, n_out, t0):
            return
        path = write(path_for(self.out, k), sim, rec, k)
        self.written = [q for q in self.written if q != path] + [path]
        keep = set(self.written[-self.keep:])
        for _, q in paths(self.out):
            if q not in keep:
                q.unlink(missing_ok=True)
        t1 = _time.perf_counter()
        self.last = t1
        self.count += 1
        self.seconds += t1 - t0
        self.bytes = path.stat().st_size


# -- reading ---------------------------------------------------------------------------------
@dataclass
class Checkpoint:
    path: Path
    meta: dict
    arrays: dict

    @property
    def time(self) -> float:
        return float(self.meta["scalars"]["time"])


def read(path) -> Checkpoint:
    """Load a checkpoint file whole (every member's CRC is checked); CheckpointError if it
    cannot be used."""
    from .jit import FINGERPRINT

    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
        meta = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise CheckpointError(f"{path.name} cannot be read ({type(exc).__name__}: {exc})") \
            from None
    if meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path.name} has format version {meta.get('format_version')!r}, "
                              f"this mpsflow reads {FORMAT_VERSION}")
    if meta.get("numerics") != FINGERPRINT:
        raise CheckpointError(
            f"{path.name} was written by other solver code (mpsflow "
            f"{meta.get('mpsflow_version')}, numerics {str(meta.get('numerics'))[:12]}; this is "
            f"{__version__}, {FINGERPRINT[:12]}): resuming from it would not give this code's "
            f"result")
    missing = [n for n in PARTICLE_ARRAYS + PROJECTION_ARRAYS if n not in arrays]
    if missing:
        raise CheckpointError(f"{path.name} lacks {missing}")
    return Checkpoint(path, meta, arrays)


def differences(meta: dict, params: RunParams, scheme: Scheme) -> list[str]:
    """``key=<checkpoint's> (command: <this>)`` for every option that differs."""
    now = config_of(params, scheme)
    then = meta["config"]
    out = []
    for part in ("run", "scheme"):
        for key in sorted(set(now[part]) | set(then.get(part, {}))):
            if key in FREE_OPTIONS:
                continue
            a, b = then.get(part, {}).get(key, "<absent>"), now[part].get(key, "<absent>")
            if a != b:
                out.append(f"{key}={a!r} (command: {b!r})")
    return out


def find_resume(out, params: RunParams, scheme: Scheme, warn=None) -> Checkpoint | None:
    """The newest usable checkpoint of ``out`` whose options match ``params`` and ``scheme``,
    or None (start from t = 0).  Unusable files (``read``) are reported through ``warn``, removed,
    and the next older one is tried.  Raises ConfigError, naming the options, when checkpoints
    exist but each usable one was written with other options, or lies past t_end."""
    warn = warn or (lambda msg: print(f"mpsflow: warning: {msg}", file=sys.stderr))
    refused, skipped = None, 0
    for _, p in paths(out):
        try:
            ck = read(p)
        except CheckpointError as exc:
            warn(f"--resume: {exc}; removed it")
            p.unlink(missing_ok=True)
            skipped += 1
            continue
        diff = differences(ck.meta, params, scheme)
        if not diff and ck.time > params.t_end * (1 + 1e-12):
            diff = [f"t_end={params.t_end!r} is before the checkpoint's time {ck.time:g} s"]
        if not diff:
            return ck
        refused = refused or (ck, diff)
    if refused is None:
        if skipped:
            warn(f"--resume: no usable checkpoint of {out} is left: the run starts from t = 0")
        return None
    ck, diff = refused
    raise ConfigError(
        f"--resume: the checkpoint {ck.path} (t = {ck.time:g} s) was written with other options: "
        f"{'; '.join(diff)}.  Run without --resume to start from t = 0 (its checkpoints then "
        f"replace these), or remove {Path(out).stem}.ckpt-*.npz")


def _amg_restore(meta: dict, arrays: dict):
    import scipy.sparse as sp

    from .linsolve import AMGSolver, _Hierarchy

    amg = AMGSolver.__new__(AMGSolver)
    vars(amg).update(meta["amg"])
    amg.hierarchies = []
    for i, attrs in enumerate(meta["amg_hierarchies"]):
        h = _Hierarchy.__new__(_Hierarchy)
        for name, kind in attrs.items():
            key = f"amg{i}.{name}"
            if kind == "array":
                val = arrays[key]
            elif kind[0] == "tuple":
                val = tuple(arrays[f"{key}.{j}"] for j in range(kind[1]))
            elif kind[0] == "csr":
                val = sp.csr_matrix((arrays[f"{key}.data"], arrays[f"{key}.indices"],
                                     arrays[f"{key}.indptr"]), shape=tuple(kind[1]))
            else:
                val = kind[1]
            setattr(h, name, val)
        amg.hierarchies.append(h)
    return amg


def restore(sim, ck: Checkpoint):
    """Put the state of checkpoint ``ck`` into ``sim`` (a fresh Simulation of the same options)
    and return the ProfileRecorder of the outputs so far, for ``sim.run(recorder=...)``."""
    from . import operators, sparse, viscosity
    from .jit import PARALLEL
    from .kernels import FLUID
    from .neighbours import neighbour_list
    from .profiles import ProfileRecorder

    meta, arrays = ck.meta, ck.arrays
    n = sim.x.size
    snaps = getattr(sim, "snapshots", None)
    want = None if snaps is None else snaps.interval
    if meta.get("snapshot_interval") != want:
        raise ConfigError(
            f"--snapshot-interval={want!r} differs from the checkpoint's "
            f"({meta.get('snapshot_interval')!r}, {ck.path.name}): resume with the same "
            f"--snapshot-interval, or remove the checkpoints to start from t = 0")
    if snaps is not None:
        snaps.times = arrays["snap.times"].tolist()
        snaps.data = {name: list(arrays[f"snap.{name}"]) for name in snaps.data}
        snaps.surface = list(arrays["snap.surface"])
    for name in PARTICLE_ARRAYS:  # in place: whatever holds these arrays sees the new state
        a, cur = arrays[name], getattr(sim, name)
        if a.shape != (n,) or a.dtype != cur.dtype:
            raise CheckpointError(f"{ck.path.name}: {name} is {a.dtype}{a.shape}, the run's "
                                  f"{cur.dtype}({n},)")
        np.copyto(cur, a)
    for name in PROJECTION_ARRAYS:  # their shape follows ppe_projection, matched above
        a, cur = arrays[name], getattr(sim, name)
        if a.shape != cur.shape or a.dtype != cur.dtype:
            raise CheckpointError(f"{ck.path.name}: {name} is {a.dtype}{a.shape}, the run's "
                                  f"{cur.dtype}{cur.shape}")
        np.copyto(cur, a)
    for name, buf in sim._buf.items():
        np.copyto(buf, arrays[f"buf.{name}"])
    for name in SCALARS:
        setattr(sim, name, meta["scalars"][name])
    for name in SERIES:
        setattr(sim, name, arrays[f"series.{name}"].tolist())
    # the neighbour list as built at the reference positions (rows in index order)
    lay = sim.layout
    sim.start, sim.nbr, _ = neighbour_list(sim._xref, sim._yref, sim.kind, sim.Lx, lay.ymin,
                                           lay.ymax, sim.cutoff)
    vg = meta["vgroups"]
    kept = (not PARALLEL and sim.lap_mode == operators.LAP_ORIGINAL
            and sim.scheme.viscosity == "explicit")
    if kept:
        cap = vg["cap"] if vg["kept"] else int(sparse.longest_row(sim.start)) + 4
        sim._vgroups_cap = cap
        sim._vgroups = viscosity.viscous_group_buffers(int((sim.kind == FLUID).sum()), cap)
    else:
        sim._vgroups_cap = 0
        sim._vgroups = viscosity.viscous_group_buffers(0, 0)
    sim._groups_key = None  # the step's argument groups are made anew with the new list
    sim._amg = _amg_restore(meta, arrays)
    sim.timers = dict(meta["timers"])
    sim._timers_before = dict(meta["timers"])
    w, f, s = meta["elapsed"]
    sim._elapsed_before = (float(w), float(f), int(s))
    rec = ProfileRecorder(sim)
    for name in RECORDS:
        a = arrays[f"rec.{name}"]
        setattr(rec, name, list(a) if a.ndim == 2 else a.tolist())
    for name in rec.extra:
        rec.extra[name] = arrays[f"rec.extra.{name}"].tolist()
    if len(rec.times) != meta["output_index"] + 1:
        raise CheckpointError(f"{ck.path.name}: {len(rec.times)} outputs recorded, expected "
                              f"{meta['output_index'] + 1}")
    return rec


def check_flags(interval, every_s, output_interval) -> tuple[int | None, float | None]:
    """Validate ``--checkpoint-interval`` / ``--checkpoint-every-s`` (ConfigError; 0 = off):
    returns (the interval in outputs, the wall-clock seconds), None where off."""
    import math

    if every_s is not None and not (math.isfinite(every_s) and every_s >= 0):
        raise ConfigError(f"--checkpoint-every-s={every_s!r} must be a number of seconds > 0 "
                          f"(0: off)")
    if not interval:  # None or 0
        return None, every_s or None
    ratio = interval / output_interval if math.isfinite(interval) else math.nan
    if not (interval > 0 and abs(ratio - round(ratio)) <= 1e-6 * max(ratio, 1.0)
            and round(ratio) >= 1):
        raise ConfigError(
            f"--checkpoint-interval={interval!r} must be a positive whole multiple of "
            f"output_interval={output_interval!r} (simulated seconds; 0: off)")
    return int(round(ratio)), every_s or None


__all__ = ["Checkpoint", "CheckpointError", "Checkpointer", "FORMAT_VERSION", "check_flags",
           "find_resume", "paths", "read", "remove_all", "restore", "state", "write"]
