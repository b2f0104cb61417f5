"""Ocean files: sound speed profiles, bathymetry, seabed, and their validation."""

import numpy as np
import pytest
from helpers import small_ocean_spec

from bot_env.acoustics.pyram_solver import compute_field
from bot_env.ocean import Ocean, load_ocean, munk_profile, shipped_oceans
from bot_env.validation import ConfigError


def test_shipped_oceans_load():
    assert {"munk", "temperate"} <= set(shipped_oceans())
    for name in shipped_oceans():
        ocean = load_ocean(name)
        assert ocean.sound_speed.max_depth >= ocean.max_depth
        assert ocean.reference, f"{name} must cite its source"


def test_munk_profile_has_its_minimum_on_the_axis():
    p = munk_profile(5000.0)
    z_min = p.depths[np.argmin(p.speeds)]
    assert abs(z_min - 1300.0) <= 10.0
    assert p.speed(1300.0) == pytest.approx(1500.0, abs=0.01)
    # independent evaluation of Munk's formula at 4000 m
    eta = 2 * (4000 - 1300) / 1300
    assert p.speed(4000.0) == pytest.approx(1500 * (1 + 0.00737 * (eta - 1 + np.exp(-eta))))


def test_thermocline_profile_shape():
    p = Ocean.from_dict(small_ocean_spec()).sound_speed
    assert p.speed(50.0) == pytest.approx(1510.0 + 0.016 * 50)
    assert p.speed(300.0) == pytest.approx(1490.0)
    assert p.speed(1000.0) == pytest.approx(1490.0 + 0.0165 * 700)


def test_load_from_path(tmp_path):
    import yaml

    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(small_ocean_spec(name="mine")))
    assert load_ocean(str(path)).name == "mine"


@pytest.mark.parametrize(
    "overrides, words",
    [
        ({"water_depth": -5.0}, ["water_depth", "-5.0", "> 0"]),
        ({"colour": "blue"}, ["unknown key", "colour"]),
        (
            {"seabed": {"sound_speed": 1600.0, "density": -1.0, "attenuation": 0.5}},
            ["seabed.density", "-1.0", "> 0"],
        ),
        ({"seabed": {"sound_speed": 1600.0, "density": 1.5}}, ["seabed", "missing", "attenuation"]),
        (
            {
                "sound_speed": {
                    "kind": "table",
                    "depths": [0, 100, 500],
                    "speeds": [1500, 1495, 1490],
                }
            },
            ["sound_speed.depths", "reaching the sea floor", "1000"],
        ),
        (
            {
                "sound_speed": {
                    "kind": "table",
                    "depths": [0, 500, 400, 1000],
                    "speeds": [1500, 1495, 1490, 1500],
                }
            },
            ["strictly increasing"],
        ),
        (
            {"sound_speed": {"kind": "table", "depths": [0, 1000], "speeds": [1500, 9000]}},
            ["9000", "1300-1800"],
        ),
        ({"sound_speed": {"kind": "warm"}}, ["sound_speed.kind", "warm", "munk"]),
        ({"volume_absorption": "francois"}, ["volume_absorption", "francois", "thorp"]),
        ({"bathymetry": [[0, 1000], [5000, 1200]]}, ["exactly one of", "water_depth"]),
    ],
)
def test_bad_ocean_inputs_name_the_field(overrides, words):
    with pytest.raises(ConfigError) as info:
        Ocean.from_dict(small_ocean_spec(**overrides))
    for w in words:
        assert w in str(info.value)


def test_bad_bathymetry():
    spec = small_ocean_spec()
    del spec["water_depth"]
    spec["bathymetry"] = [[0, 1000], [0, 900]]
    with pytest.raises(ConfigError, match=r"bathymetry.*strictly increasing"):
        Ocean.from_dict(spec)
    spec["bathymetry"] = [[0, 900], [5000, 1000]]
    ocean = Ocean.from_dict(spec)
    assert not ocean.is_range_independent
    assert ocean.water_depth(2500.0) == pytest.approx(950.0)


def test_unknown_ocean_name_lists_the_shipped_ones():
    with pytest.raises(ConfigError, match="temperate"):
        load_ocean("atlantis")


@pytest.mark.parametrize(
    "frequency, depth, words",
    [
        (0.0, 100.0, ["frequency", "0.0", "> 0"]),
        (-50.0, 100.0, ["frequency", "-50.0"]),
        (100.0, 1200.0, ["source_depth", "1200.0", "sea floor", "1000"]),
        (100.0, 0.0, ["source_depth", "0.0", "> 0"]),
    ],
)
def test_bad_field_requests(small_ocean, small_grid, frequency, depth, words):
    with pytest.raises(ConfigError) as info:
        compute_field(small_ocean, frequency, depth, small_grid)
    for w in words:
        assert w in str(info.value)
