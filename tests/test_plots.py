"""mpsflow.plots: every figure of the study drawn from a synthetic summary."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "workflow"))
from synthetic import GRID_T_END as T_END  # noqa: E402
from synthetic import synthetic_grid  # noqa: E402

from mpsflow.analysis import analyse_run  # noqa: E402
from mpsflow.summary import collect  # noqa: E402


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    runs = synthetic_grid(tmp_path_factory.mktemp("runs"))
    return collect([analyse_run(r, T_END[k[0]], T_END[k[0]] / 2, t_spinup=0.04)
                    for k, r in runs.items()])


def test_plots(summary, tmp_path):
    from mpsflow.plots import FIGURES, make_figures

    paths = make_figures(summary, tmp_path)
    assert len(paths) == 2 * len(FIGURES)
    for p in paths:
        assert p.stat().st_size > 10_000
