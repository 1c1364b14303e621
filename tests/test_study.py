"""mpsflow.study: the sweeps a configuration asks for and its cross-checks (key names)."""
import copy
from pathlib import Path

import pytest
import yaml

from mpsflow import study
from mpsflow.scheme import Scheme

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"


def resolved(overrides=None, base="config.yaml"):
    """config.yaml (or another file) with ``overrides`` deep-merged, schema defaults set."""
    from snakemake.utils import update_config, validate

    cfg = yaml.safe_load((ROOT / base).read_text())
    update_config(cfg, overrides or {})
    validate(cfg, str(SCHEMA))
    return cfg


def test_the_shipped_configs_have_no_problems():
    for name in ("config.yaml", "config/quick.yaml"):
        assert study.config_problems(resolved(base=name)) == [], name


def test_sweep_sizes_of_the_default_config():
    cfg = resolved()
    assert len(study.main_runs(cfg)) == 2 * 5 * 4
    assert len(study.normal_gravity_runs(cfg)) == 4 * 2 * 1 * 2
    assert len(study.scheme_study_runs(cfg)) == 40
    assert len(study.L_study_runs(cfg)) == 2 * 3 * 2 * 2 * 2
    assert {r[0] for r in study.normal_gravity_runs(cfg)} == {"paper_default"}


@pytest.mark.parametrize("overrides,expect", [
    ({"timing": {"poiseuille": {"t_spinup": 0.015}}},
     "config key 'timing.poiseuille.t_spinup': 0.015 is not a multiple of output_interval=0.01"),
    ({"timing": {"falling_film": {"t_spinup": 2.0}}},
     "config key 'timing.falling_film.t_spinup': 2.0 is past t_end=1.5"),
    ({"timing": {"poiseuille": {"t_compare": 6.0}}},
     "config key 'timing.poiseuille.t_compare': 6.0 is past t_end=5.0"),
    ({"scheme_studies": ["consistant"]},
     "config key 'scheme_studies': 'consistant' is not one of ablation.variants"),
    ({"L_study": {"variants": ["nope"]}}, "config key 'L_study.variants': 'nope'"),
    ({"L_study": {"L": [0.0105]}}, "config key 'L_study': spacing=0.001 does not divide L=0.0105"),
    ({"ablation": {"variants": {"bad": {"gradient": "bogus"}}}},
     "config key 'ablation.variants.bad': gradient='bogus' is not allowed"),
    ({"analysis": {"delta_nu_bounds": [2.0, 3.0]}},
     "config key 'analysis.delta_nu_bounds': [2.0, 3.0] must satisfy lo < 1 < hi"),
    ({"spacings": [0.0007]}, "config key 'spacings': spacing=0.0007"),
])
def test_problems_name_the_key(overrides, expect):
    problems = study.config_problems(resolved(overrides))
    assert any(expect in p for p in problems), problems


def test_schema_errors_name_the_key_and_the_allowed_values():
    cfg = yaml.safe_load((ROOT / "config/quick.yaml").read_text())
    bad = copy.deepcopy(cfg)
    bad["cases"] = ["poiseuile"]
    bad["angels"] = [5]
    errs = study.schema_errors(bad, yaml.safe_load(SCHEMA.read_text()))
    assert any("config key 'cases.0'" in e and "allowed" in e for e in errs), errs
    assert any("angels" in e for e in errs), errs


def test_analysis_params_follow_the_timing_block():
    cfg = resolved()
    p = study.analysis_params(cfg, "poiseuille", cfg["ablation"]["timing"], {"variant": "x"})
    assert (p["t_compare"], p["mean_window"], p["t_spinup"]) == (2.0, 1.0, 0.01)
    assert p["labels"] == {"variant": "x"}
    assert study.analysis_params(cfg, "falling_film")["t_spinup"] == 0.04


def test_ablation_run_selects_variants():
    cfg = resolved({"ablation": {"run": ["paper_default", "consistent"]}})
    assert {r[0] for r in study.ablation_runs(cfg)} == {"paper_default", "consistent"}
    bad = resolved({"ablation": {"run": ["nope"]}})
    assert any("config key 'ablation.run': 'nope'" in p for p in study.config_problems(bad))


def test_run_cost_orders_the_runs_by_particle_steps_and_inclination():
    """The order the pipeline starts its simulations in: more particle-steps cost more (a
    0.2 mm run 6.25x a 0.5 mm one of the same case and time), and at one spacing and time the
    steeper channel or film costs more, the film's cost growing faster (its PPE iterations do)."""
    cost = study.run_cost
    assert (cost("poiseuille", 5, 0.0002, 5.0)
            == pytest.approx(6.25 * cost("poiseuille", 5, 0.0005, 5.0)))
    for case in ("poiseuille", "falling_film"):
        costs = [cost(case, a, 0.0002, 1.5) for a in (2, 5, 7.5, 10, 15)]
        assert costs == sorted(costs) and len(set(costs)) == 5
    channel = cost("poiseuille", 15, 0.0002, 1.5) / cost("poiseuille", 2, 0.0002, 1.5)
    film = cost("falling_film", 15, 0.0002, 1.5) / cost("falling_film", 2, 0.0002, 1.5)
    assert 1.2 < channel < film < 2.0
    # the paper's sweep: the five 0.2 mm channels (t_end 5 s) first, then the 0.2 mm films
    cfg = yaml.safe_load((Path(__file__).resolve().parents[1] / "config.yaml").read_text())
    order = sorted(study.main_runs(cfg), key=lambda r: -cost(*r, cfg["timing"][r[0]]["t_end"]))
    assert [r[2] for r in order[:10]] == [0.0002] * 10
    assert [r[0] for r in order[:5]] == ["poiseuille"] * 5
    assert [r[1] for r in order[:5]] == [15, 10, 7.5, 5, 2]


# ---- the validation block (the flows beyond the paper) ------------------------------------------
def test_validation_runs_of_the_default_config():
    cfg = resolved()
    runs = study.validation_runs(cfg)
    assert len(runs) == 2 * 2 * 4 + 2 * 2  # couette, resting layer: 4 spacings; dam break: 2
    assert ("dam_break", "paper", 0.00365) in runs
    opts = study.validation_options(cfg, "dam_break", 0.0073)
    assert opts["nu"] == 1e-6 and opts["case_options"]["a"] == 0.146 and opts["t_end"] == 0.3
    assert study.validation_scheme(cfg, "dam_break", "consistent")["collision"] is True
    assert study.validation_snapshot_interval(cfg, "couette") is None
    twins = study.validation_twins(cfg, "dam_break")
    assert twins and all(set(w) <= set(Scheme().to_dict()) for w in twins)
    assert study.validation_twins(cfg, "couette") == []
    assert study.validation_twin_runs(cfg) == [(c, p, s, k) for c, p, s in runs
                                               if c == "dam_break" for k in range(len(twins))]


@pytest.mark.parametrize("overrides,expect", [
    ({"validation": {"couette": {"U": -0.01}}},
     "config key 'validation.couette': couette.U=-0.01 must be > 0"),
    ({"validation": {"couette": {"V": 1.0}}},
     "config key 'validation.couette': unknown couette parameter 'V'; allowed: ['U']"),
    ({"validation": {"dam_break": {"a": 0.3}}},
     "config key 'validation.dam_break': dam_break.a=0.3: the column (height 2a = 0.6 m) must "
     "fit under dam_break.tank_height=0.438"),
    ({"validation": {"dam_break": {"tank_width": 0.5}}},
     "config key 'validation.dam_break.spacings': spacing=0.0073 does not divide "
     "dam_break.tank_width=0.5"),
    ({"validation": {"resting_layer": {"H": 0.0105}}},
     "config key 'validation.spacings': spacing=0.0002 does not divide resting_layer.H=0.0105"),
    ({"validation": {"poiseuille": {"U": 1.0}}},
     "config key 'validation.poiseuille': 'poiseuille' is not a validation flow; choose one of "
     "['couette', 'resting_layer', 'dam_break']"),
    ({"validation": {"dam_break": {"snapshot_interval": 0.007}}},
     "config key 'validation.dam_break.snapshot_interval'"),
    ({"validation": {"dam_break": {"scheme": {"collision": "maybe"}}}},
     "config key 'validation.dam_break.scheme': collision='maybe' must be of type bool"),
    ({"validation": {"dam_break": {"twins": [{"ppe_rtol": 2.0}]}}},
     "config key 'validation.dam_break.twins[0]': ppe_rtol=2.0 must lie in (0.0, 1.0)"),
    ({"validation": {"dam_break": {"twins": [{"ppe_rtoll": 1e-9}]}}},
     "config key 'validation.dam_break.twins[0]'"),
])
def test_validation_problems_name_the_key(overrides, expect):
    problems = study.config_problems(resolved(overrides))
    assert any(expect in p for p in problems), problems
