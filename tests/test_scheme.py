"""scheme.py: option validation (errors that name the key), presets and the kernel codes."""
import pytest

from mpsflow import ppe
from mpsflow.scheme import (CODES, ConfigError, RunParams, Scheme, check_compatible,
                            scheme_preset, split_options)


def test_unknown_option_is_refused_with_a_did_you_mean_that_names_the_key():
    with pytest.raises(ConfigError, match=r"unknown scheme option 'gradiant' \(did you mean "
                                          r"'gradient'\?\)") as exc:
        Scheme.from_dict({"gradiant": "pmin"})
    assert "allowed:" in str(exc.value)
    with pytest.raises(ConfigError, match=r"unknown run option 'spacin' \(did you mean "
                                          r"'spacing'\?\)"):
        RunParams.from_dict({"spacin": 0.001})
    with pytest.raises(ConfigError, match=r"unknown option 'viscosty' \(did you mean "
                                          r"'viscosity'\?\)"):
        split_options({"viscosty": "explicit"})


@pytest.mark.parametrize("key, value, words", [
    ("gradient", "steep", ["gradient='steep'", "pmin", "paper", "corrected"]),
    ("ppe_rtol", 2.0, ["ppe_rtol=2.0", "(0.0, 1.0)"]),
    ("step_retries", 30, ["step_retries=30", "0..20"]),
    ("ppe_maxiter", "many", ["ppe_maxiter='many'", "int"]),
])
def test_bad_value_names_the_key_the_value_and_what_is_allowed(key, value, words):
    with pytest.raises(ConfigError) as exc:
        Scheme.from_dict({key: value})
    for w in words:
        assert w in str(exc.value)
    assert exc.value.key == key


def test_strings_from_the_command_line_are_coerced_to_the_field_types():
    s = Scheme.from_dict({"ppe_rtol": "1e-6", "ppe_maxiter": "50", "collision": "yes"})
    assert (s.ppe_rtol, s.ppe_maxiter, s.collision) == (1e-6, 50, True)
    assert RunParams.from_dict({"angle": "7.5"}).angle == 7.5


def test_every_coded_option_maps_each_allowed_choice_to_a_distinct_code():
    for option, codes in CODES.items():
        assert sorted(codes.values()) == list(range(len(codes))), option
        for choice, code in codes.items():
            assert Scheme.from_dict({option: choice}).code(option) == code
    assert Scheme().code("clip_negative_pressure") == ppe.CLIP_FREE_SURFACE


def test_least_squares_laplacian_needs_explicit_viscosity():
    with pytest.raises(ConfigError, match="least_squares.*explicit"):
        Scheme(laplacian="least_squares", viscosity="implicit")


def test_presets_and_overrides():
    c = scheme_preset("consistent", relaxation=0.1)
    assert (c.gradient, c.source, c.laplacian, c.relaxation) == ("corrected", "mixed",
                                                                 "least_squares", 0.1)
    assert scheme_preset("paper") == Scheme()
    with pytest.raises(ConfigError, match="preset='exact'.*consistent"):
        scheme_preset("exact")


def test_run_params_refuse_a_spacing_that_does_not_divide_the_box_and_a_short_box():
    with pytest.raises(ConfigError, match="spacing=0.0007 does not divide L"):
        RunParams(spacing=0.0007)
    with pytest.raises(ConfigError, match="periodic_length=0.006 is too short"):
        check_compatible(RunParams(spacing=0.001, periodic_length=0.006), Scheme(skin=1.0))
    check_compatible(RunParams(spacing=0.001), Scheme())


def test_force_is_table_1():
    fx, fy = RunParams(angle=30.0, g=10.0, normal_gravity_scale=0.5).force
    assert fx == pytest.approx(5.0, rel=1e-14)
    assert fy == pytest.approx(-0.5 * 10.0 * 3 ** 0.5 / 2, rel=1e-14)
