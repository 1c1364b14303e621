"""A bad config value stops the workflow before any job, naming the key; nothing is written."""
import copy

import pytest
import yaml

from conftest import QUICK, snakemake

BASE = yaml.safe_load(QUICK.read_text())


def _set(cfg, dotted, value):
    keys = dotted.split(".")
    node = cfg
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value


@pytest.mark.parametrize(
    "key,value,expect",
    [
        ("physics.nu", -1.0, "physics.nu"),
        ("angels", [5], "angels"),
        ("cases", ["poiseuile"], "cases.0"),
        ("scheme", {"gradient": "bogus"}, "gradient"),
        ("timing.poiseuille.t_compare", 0.3, "timing.poiseuille.t_compare"),
        ("spacings", [0.0007], "config key 'spacings': spacing=0.0007"),
        ("timing.poiseuille.output_interval", 1.0,
         "config key 'timing.poiseuille.output_interval': output_interval=1.0 is longer"),
    ],
)
def test_bad_config_fails_before_any_job(tmp_path, key, value, expect):
    cfg = copy.deepcopy(BASE)
    _set(cfg, key, value)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    wd = tmp_path / "wd"
    wd.mkdir()
    res = snakemake(wd, "-j1", configfile=bad, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert "invalid configuration" in out
    assert expect in out, out[-2000:]
    assert not (wd / "results").exists()
