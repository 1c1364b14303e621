"""Particle layouts of the paper's two benchmark cases (§4.1 Poiseuille, §4.2 falling film).

Conventions (used identically by the solver, the profiles and the analytic comparison):

* x is periodic with length ``periodic_length``; particles sit at x = (i + 1/2) l0.
* The plate is a layer of wall particles at y = 0 followed by two dummy layers at -l0, -2l0
  (§2.2.1, Fig. 1).  No slip is thus imposed at the wall-particle centres, y = 0.
* Poiseuille: a second wall at y = L (dummies at L + l0, L + 2l0); fluid layers at y = j l0,
  j = 1 .. L/l0 - 1.  The series solution uses the plate distance L.
* Falling film: fluid layers at y = j l0, j = 1 .. L/l0, free surface on top.  Each layer stands for
  a slab l0 thick, so the surface lies half a spacing above the top layer: the series solution uses
  L_eff = (mean height of the top layer) + l0/2, measured in the run (nominally L + l0/2).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels import DUMMY, FLUID, WALL
from .scheme import RunParams


@dataclass
class Layout:
    x: np.ndarray
    y: np.ndarray
    kind: np.ndarray      # FLUID / WALL / DUMMY
    plane: np.ndarray     # y of the wall plane a boundary particle belongs to (nan for fluid)
    normal: np.ndarray    # +1 for the bottom plate, -1 for the top one (0 for fluid)
    layer_y: np.ndarray   # nominal heights of the fluid layers (the output's y coordinate)
    Lx: float
    ymin: float           # search-grid extent; a fluid particle outside (y_low, y_high) is lost
    ymax: float
    y_low: float
    y_high: float
    has_top_wall: bool

    @property
    def counts(self):
        return {name: int((self.kind == k).sum()) for name, k in
                (("n_fluid", FLUID), ("n_wall", WALL), ("n_dummy", DUMMY))}


def build(params: RunParams) -> Layout:
    """The initial particles of ``params.case`` (perturbed by ``params.perturbation`` if > 0)."""
    l0, L, Lx = params.spacing, params.L, params.periodic_length
    nx = int(round(Lx / l0))
    ny = int(round(L / l0))
    xs = (np.arange(nx) + 0.5) * l0
    if params.case == "poiseuille":
        fluid_j = np.arange(1, ny)
        has_top = True
    elif params.case == "falling_film":
        fluid_j = np.arange(1, ny + 1)
        has_top = False
    else:  # RunParams already refuses this
        raise ValueError(params.case)

    parts_x, parts_y, parts_k, parts_plane, parts_normal = [], [], [], [], []

    def add(yvals, kind, plane, normal):
        gx, gy = np.meshgrid(xs, yvals, indexing="xy")
        parts_x.append(gx.ravel())
        parts_y.append(gy.ravel())
        parts_k.append(np.full(gx.size, kind, dtype=np.int8))
        parts_plane.append(np.full(gx.size, plane))
        parts_normal.append(np.full(gx.size, normal))

    add(fluid_j * l0, FLUID, np.nan, 0.0)
    add([0.0], WALL, 0.0, 1.0)
    add([-l0, -2 * l0], DUMMY, 0.0, 1.0)
    if has_top:
        add([L], WALL, L, -1.0)
        add([L + l0, L + 2 * l0], DUMMY, L, -1.0)

    x = np.concatenate(parts_x)
    y = np.concatenate(parts_y)
    kind = np.concatenate(parts_k)
    if params.perturbation > 0:
        rng = np.random.default_rng(params.seed)
        fl = kind == FLUID
        amp = params.perturbation * l0
        x[fl] = np.mod(x[fl] + rng.uniform(-amp, amp, fl.sum()), Lx)
        y[fl] = y[fl] + rng.uniform(-amp, amp, fl.sum())
    if has_top:
        ymin, ymax = -3 * l0, L + 3 * l0
        y_high = L
    else:
        ymin, ymax = -3 * l0, 2.0 * L + 3 * l0
        y_high = 2.0 * L
    return Layout(
        x=x, y=y, kind=kind, plane=np.concatenate(parts_plane),
        normal=np.concatenate(parts_normal), layer_y=fluid_j * l0, Lx=Lx, ymin=ymin, ymax=ymax,
        y_low=0.0, y_high=y_high, has_top_wall=has_top,
    )
