"""The first ``gym.make`` of a scenario says what it computes, a cached one nothing (issue 25)."""

from __future__ import annotations

import gymnasium as gym

import bot_env  # noqa: F401  (registers the envs)
from bot_env.acoustics.cache import FieldCache

#: scenario 1 with coarse fields (a fraction of a second each)
COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    },
}


def test_gym_make_says_once_which_fields_it_computes_and_nothing_on_a_cache_hit(tmp_path, capsys):
    cache = FieldCache(tmp_path / "tl")
    env = gym.make("bot_env/Scenario1-v0", field_cache=cache, **COARSE)
    env.close()
    err = capsys.readouterr().err
    (line,) = err.splitlines()  # one line, off a terminal too (no bar there)
    assert cache.misses >= 2
    assert line.startswith(f"bot_env: computing {cache.misses} TL fields with PyRAM"), line
    sc = env.unwrapped.scenario
    for hz in {t.tonal_frequency for t in sc.targets} | {sc.carrier.radiated_frequency}:
        assert f"at {hz:g} Hz from source" in line, line
    assert "on a quiet core" in line and "then cached for later runs" in line
    again = FieldCache(tmp_path / "tl")
    gym.make("bot_env/Scenario1-v0", field_cache=again, **COARSE).close()
    assert again.misses == 0
    assert capsys.readouterr().err == ""  # every field from the cache: not a word
