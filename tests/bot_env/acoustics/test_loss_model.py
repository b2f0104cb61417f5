"""The loss model: fields per source depth, reciprocity and the cache."""

import numpy as np
import pytest
from helpers import small_ocean_spec

from bot_env.acoustics.loss_model import TransmissionLossModel, build_fields
from bot_env.acoustics.pyram_solver import compute_field
from bot_env.acoustics.settings import SolverSettings
from bot_env.ocean import Ocean


def test_pyram_is_reciprocal_between_depths(small_ocean, small_grid):
    """TL(z1 -> z2, r) = TL(z2 -> z1, r) in a range-independent ocean (PyRAM vs itself).

    Point-sampled fields, so that source and receiver are both points (a cell-averaged field
    smooths the receiver side only; docs/acoustics.md gives the size of that asymmetry).
    """
    # dr = 25 m and dz = 0.5 m at 100 Hz: every range and depth queried is a solver point
    settings = SolverSettings(dr_wavelengths=5 / 3, dz_wavelengths=1 / 30, cell_average=False)
    model = TransmissionLossModel(
        small_ocean, 100.0, grid=small_grid, settings=settings, cache=False, use_reciprocity=False
    )
    r = np.arange(500.0, 3001.0, 50.0)
    for z1, z2 in [(100.0, 400.0), (50.0, 250.0)]:
        forward = model.loss(z1, z2, r)
        backward = model.loss(z2, z1, r)
        diff = np.abs(forward - backward)
        assert diff.mean() < 0.05, diff.mean()
        assert diff.max() < 0.5, diff.max()
    # and the swap is not trivially true: other depth pairs differ by many dB
    assert np.abs(model.loss(100.0, 400.0, r) - model.loss(100.0, 250.0, r)).mean() > 2.0


class Counting:
    def __init__(self):
        self.depths = []

    def __call__(self, ocean, f, zs, grid, settings):
        self.depths.append(zs)
        return compute_field(ocean, f, zs, grid, settings)


def test_reciprocity_answers_varying_sources_from_one_field(small_ocean, small_grid):
    counter = Counting()
    model = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=False, compute=counter)
    assert model.use_reciprocity
    carrier_depths = np.array([100.0, 150.0, 200.0, 250.0])
    out = model.loss(carrier_depths, 300.0, 2000.0)
    assert counter.depths == [300.0]
    expected = model.field(300.0).tl(2000.0, carrier_depths)
    np.testing.assert_allclose(out, expected)


def test_sloping_floor_computes_one_field_per_source_depth(small_grid):
    spec = small_ocean_spec()
    del spec["water_depth"]
    spec["bathymetry"] = [[0.0, 1000.0], [3000.0, 800.0]]
    ocean = Ocean.from_dict(spec)
    counter = Counting()
    model = TransmissionLossModel(ocean, 100.0, grid=small_grid, cache=False, compute=counter)
    assert not model.use_reciprocity
    out = model.loss(np.array([100.0, 200.0, 100.0]), 300.0, np.array([1000.0, 1500.0, 2000.0]))
    assert sorted(counter.depths) == [100.0, 200.0]
    assert out[0] == pytest.approx(float(model.field(100.0).tl(1000.0, 300.0)))
    with pytest.raises(ValueError, match=r"use_reciprocity.*sloping"):
        TransmissionLossModel(ocean, 100.0, use_reciprocity=True)


def test_build_fields_builds_a_depth_family_once(small_ocean, small_grid):
    counter = Counting()
    model = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=False, compute=counter)
    build_fields([(model, z) for z in (100.0, 150.0, 100.000001)], progress=False)
    assert counter.depths == [100.0, 150.0]


def test_computing_a_field_is_said_on_the_logger_with_its_estimate(small_ocean, small_grid, caplog):
    counter = Counting()
    model = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=False, compute=counter)
    with caplog.at_level("INFO", logger="bot_env"):
        model.field(100.0)
        model.field(100.0)  # from memory: nothing computed, nothing said
    lines = [r.getMessage() for r in caplog.records if r.name == "bot_env"]
    assert len(lines) == 2, lines
    assert "computing the TL field" in lines[0] and "100 Hz" in lines[0]
    assert "estimated" in lines[0] and " s on a quiet core" in lines[0]
    assert "done in" in lines[1]


def test_bot_cli_shows_the_progress_lines_on_a_terminal_only(capsys, monkeypatch):
    import logging
    import sys

    from agents.cli import _show_progress_lines

    log = logging.getLogger("bot_env")
    before = list(log.handlers), log.level
    try:
        _show_progress_lines()  # captured stderr is not a terminal: nothing added
        assert not any(getattr(h, "_bot_cli", False) for h in log.handlers)
        monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
        _show_progress_lines()
        _show_progress_lines()  # once only
        assert sum(getattr(h, "_bot_cli", False) for h in log.handlers) == 1
        log.info("bot_env: hello")
        assert "bot_env: hello" in capsys.readouterr().err
    finally:
        log.handlers[:] = before[0]
        log.setLevel(before[1])


def test_build_fields_computes_the_missing_fields_once_under_one_bar(
    small_ocean, small_grid, tmp_path, capsys
):
    from bot_env.acoustics.cache import FieldCache
    from bot_env.acoustics.loss_model import build_fields

    counter = Counting()
    cache = FieldCache(tmp_path / "tl")
    a = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=cache, compute=counter)
    b = TransmissionLossModel(small_ocean, 150.0, grid=small_grid, cache=cache, compute=counter)
    assert not a.has_field(100.0)
    fields = build_fields([(a, 100.0), (b, 100.0), (a, 100.004), (a, 200.0)], progress=True)
    assert counter.depths == [100.0, 100.0, 200.0]  # the duplicate depth (to 1 cm) once
    assert fields[0] is a.field(100.0) and fields[1] is b.field(100.0)
    assert fields[2] is fields[0] and fields[3] is a.field(200.0)
    err = capsys.readouterr().err
    assert "TL fields to compute: 3" in err and "on a quiet core" in err, err
    # all cached now, on disk too: a fresh model computes nothing and shows no bar
    fresh = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=cache, compute=counter)
    assert fresh.has_field(200.0)
    build_fields([(fresh, 100.0), (fresh, 200.0)], progress=True)
    assert counter.depths == [100.0, 100.0, 200.0]
    assert "TL fields" not in capsys.readouterr().err


def test_build_fields_says_once_what_it_computes_but_shows_no_bar_off_a_terminal(
    small_ocean, small_grid, tmp_path, capsys
):
    """Issue 25: a cache miss is said in one line (what, where, how long) even off a terminal;
    fields from the cache say nothing; ``progress=False`` says nothing either."""
    from bot_env.acoustics.cache import FieldCache

    cache = FieldCache(tmp_path / "tl")
    a = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=cache)
    b = TransmissionLossModel(small_ocean, 150.0, grid=small_grid, cache=cache)
    build_fields([(a, 100.0), (a, 250.0), (b, 100.0), (a, 100.0)])  # progress=None
    err = capsys.readouterr().err
    assert "TL fields to compute" not in err  # captured stderr is not a terminal: no bar
    (line,) = err.splitlines()
    assert line.startswith("bot_env: computing 3 TL fields with PyRAM"), line
    assert f"not in the TL cache {tmp_path / 'tl'}" in line
    assert "at 100 Hz from sources at 100 and 250 m" in line
    assert "at 150 Hz from source at 100 m" in line
    assert f"ocean {small_ocean.name!r}" in line
    seconds = a.estimated_seconds() * 2 + b.estimated_seconds()
    about = f"about {seconds:.0f} s" if seconds >= 1 else "under 1 s"
    assert f"; {about} on a quiet core (2-3 times that on a busy machine)" in line
    # the same fields again, from the disk cache by fresh models: nothing said
    fresh = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=cache)
    build_fields([(fresh, 100.0), (fresh, 250.0)])
    assert capsys.readouterr().err == ""
    other = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=False)
    build_fields([(other, 100.0)], progress=False)
    assert capsys.readouterr().err == ""
    build_fields([(other, 50.0)])
    (line,) = capsys.readouterr().err.splitlines()
    assert "1 TL field with PyRAM (no TL cache: computed every time)" in line, line
