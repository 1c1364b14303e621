"""The flows mpsflow runs, one module each; this is their one list (``CASES``).

Each module defines ``CASE``, a :class:`base.Case` holding what is that flow's own: its layout,
parameters and their checks, body force, reference and comparison rule, default timing and the
time series its run file records.  The solver, profiles, analysis, CLI, plots and the workflow
ask the case (``get(name)``) and branch on no case name.  Adding a flow: docs/cases.md.
"""
from __future__ import annotations

from ..scheme import ConfigError
from . import couette, dam_break, falling_film, poiseuille, resting_layer
from .base import Case, Layout, Param

#: every case, in the order tables and figures list them
CASES: dict[str, Case] = {c.name: c for c in (poiseuille.CASE, falling_film.CASE, couette.CASE,
                                                resting_layer.CASE, dam_break.CASE)}


def names() -> tuple[str, ...]:
    """Every case name (the CLI's --case choices, the workflow's wildcard)."""
    return tuple(CASES)


def profile_study_names() -> tuple[str, ...]:
    """The cases of the paper's study (config ``cases``: profiles against a series solution
    over angle x spacing, ``analysis.analyse_run``)."""
    return tuple(n for n, c in CASES.items() if c.profile_study)


def validation_names() -> tuple[str, ...]:
    """The flows beyond the paper (the ``validation`` target, config ``validation``)."""
    return tuple(n for n, c in CASES.items() if not c.profile_study)


def get(name: str) -> Case:
    """The case called ``name``; ConfigError listing the known ones otherwise."""
    try:
        return CASES[name]
    except (KeyError, TypeError):
        raise ConfigError(f"case={name!r} is not allowed; choose one of {list(CASES)}") from None


def build(params) -> Layout:
    """The initial particles of ``params.case`` (perturbed by ``params.perturbation`` if > 0)."""
    return get(params.case).build(params)


__all__ = ["CASES", "Case", "Layout", "Param", "build", "get", "names", "profile_study_names",
           "validation_names"]
