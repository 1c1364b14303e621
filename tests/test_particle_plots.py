"""Pictures of the particle snapshots (mpsflow.particle_plots) and `mpsflow plot`."""
import numpy as np
import pytest
import xarray as xr
from PIL import Image, ImageSequence

from mpsflow import analytic, particle_plots
from mpsflow.cli import PLOT_FIELDS, main
from mpsflow.kernels import DUMMY, FLUID, WALL
from mpsflow.snapshots import row_mean_ax_pressure


@pytest.fixture(scope="module")
def run(snapshot_runs):
    with xr.open_dataset(snapshot_runs["with"]) as ds:
        return ds.load()


@pytest.fixture
def captured(monkeypatch):
    """The figures the plot functions would save, kept open for inspection."""
    figs = []

    def keep(fig, path):
        figs.append(fig)
        return path

    monkeypatch.setattr(particle_plots, "_save_png", keep)
    yield figs
    import matplotlib.pyplot as plt

    for f in figs:
        plt.close(f)


def test_the_cli_lists_every_field():
    assert tuple(particle_plots.FIELDS) == PLOT_FIELDS


@pytest.mark.parametrize("field, label", [("pressure", "(Pa)"), ("speed", "(m/s)"),
                                          ("vx", "(m/s)"), ("pnd", "n / n0"),
                                          ("pressure_deviation", "(Pa)"),
                                          ("vx_ratio", "u_x / u_exact")])
def test_snapshot_figure_colours_fluid_and_marks_boundaries(run, captured, field, label):
    particle_plots.plot_snapshot(run, field, 0.1, "unused.png")
    fig = captured[0]
    ax, cax = fig.axes
    assert label in cax.get_ylabel()
    kind = run["particle_kind"].values
    wall, dummy, fluid = ax.collections
    assert len(wall.get_offsets()) == (kind == WALL).sum()
    assert len(dummy.get_offsets()) == (kind == DUMMY).sum()
    i = 4  # t = 0.1 s
    fl = kind == FLUID
    np.testing.assert_allclose(fluid.get_offsets()[:, 0], run["particle_x"].values[i, fl])
    want = particle_plots.field_values(run, field, i)[fl]
    np.testing.assert_allclose(np.asarray(fluid.get_array()), want)
    assert "t = 0.1 s" in ax.get_title()


def test_field_values(run):
    i = 9
    a = run.attrs
    fl = run["particle_kind"].values == FLUID
    y = run["particle_y"].values[i]
    exact = analytic.poiseuille(y, 0.2, a["F_x"], a["nu"], a["L"])
    np.testing.assert_allclose(particle_plots.vx_ratio(run, i)[fl] * exact[fl],
                               run["particle_u"].values[i, fl])
    np.testing.assert_allclose(particle_plots.field_values(run, "pnd", i),
                               run["particle_pnd"].values[i] / a["n0"])
    dev = particle_plots.pressure_deviation(run, i)
    assert abs(dev[fl].mean()) < 1e-9
    # the deviation removes rho F_y y: what is left is far below the hydrostatic range
    hydro = a["rho"] * abs(a["F_y"]) * a["L"]
    assert np.abs(dev[fl]).max() < 0.2 * hydro


def test_pressure_deviation_of_a_hydrostatic_film_is_zero():
    rho, fy, H = 1000.0, -9.0, 0.01
    y = np.array([[0.002, 0.005, 0.009]])
    ds = xr.Dataset({"particle_y": (("snapshot_time", "particle"), y),
                     "particle_pressure": (("snapshot_time", "particle"), rho * fy * (y - H)),
                     "particle_kind": ("particle", np.zeros(3, np.int8)),
                     "L_eff": ("time", [H, H])},
                    coords={"snapshot_time": [0.5], "time": [0.0, 1.0]},
                    attrs={"rho": rho, "F_y": fy, "case": "falling_film", "L": 0.02})
    np.testing.assert_allclose(particle_plots.pressure_deviation(ds, 0), 0.0, atol=1e-12)


def test_plot_writes_a_png(snapshot_runs, tmp_path, capsys):
    out = tmp_path / "p.png"
    assert main(["plot", str(snapshot_runs["with"]), "--field", "pressure", "--time", "0.11",
                 "--out", str(out)]) == 0
    assert "t = 0.1 s, the nearest to --time=0.11" in capsys.readouterr().err
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] > 300
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.png"]


def test_animation_has_a_frame_per_snapshot_and_reports_progress(snapshot_runs, tmp_path,
                                                                  capsys):
    out = tmp_path / "a.gif"
    assert main(["plot", str(snapshot_runs["with"]), "--field", "speed", "--animate",
                 str(out), "--fps", "5"]) == 0
    assert "[mpsflow] animation: frame 10 / 10" in capsys.readouterr().err
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert sum(1 for _ in ImageSequence.Iterator(im)) == 10
        assert im.info["duration"] == 200
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]  # no temporary left


def test_damping_figures_and_table(run, captured):
    runs = {"paper": run, "other": run}
    particle_plots.plot_damping_field(runs, "pressure_deviation", [0.1, 0.2], "unused.png",
                                      limit=5.0)
    fig = captured[0]
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 4
    assert panels[0].collections[2].norm.vmin == -5.0
    particle_plots.plot_row_force(runs, [1, 5], "unused.png")
    ax = captured[1].axes[0]
    a = row_mean_ax_pressure(run, 1)
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), a)
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), row_mean_ax_pressure(run, 5))
    assert ax.lines[2].get_ydata()[0] == pytest.approx(run.attrs["F_x"])
    tab = particle_plots.row_force_table(runs, [1, 5], t_from=0.1)
    assert tab["run"].tolist() == ["paper", "paper", "other", "other"]
    assert tab["row"].tolist() == [1, 5, 1, 5]
    late = a[run["snapshot_time"].values >= 0.1 - 1e-12]
    assert tab["snapshots"].tolist() == [6, 6, 6, 6]
    assert tab["mean"].iloc[0] == pytest.approx(late.mean())
    assert tab["rms_over_F_x"].iloc[0] == pytest.approx(np.sqrt((late ** 2).mean())
                                                        / run.attrs["F_x"])
