"""The disk cache of TL fields: keys, atomic writes, corruption detection, concurrency."""

import multiprocessing as mp

import numpy as np
import pytest

from bot_env.acoustics.cache import CorruptCacheWarning, FieldCache, field_key
from bot_env.acoustics.field import TLField
from bot_env.acoustics.loss_model import TransmissionLossModel
from bot_env.paths import cache_dir


def synthetic_field(seed: int = 0) -> TLField:
    rng = np.random.default_rng(seed)
    return TLField(
        np.arange(50) * 100.0, np.arange(40) * 5.0, rng.uniform(40, 120, (40, 50)), 50.0, 300.0
    )


def test_cache_location_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("BOT_ENV_CACHE_DIR", str(tmp_path / "here"))
    assert cache_dir() == tmp_path / "here"
    assert FieldCache().root == tmp_path / "here" / "tl"


def test_key_depends_on_every_part():
    base = {"frequency": 300.0, "source_depth": 100.0, "grid": {"a": 1}}
    k = field_key(base)
    assert k == field_key(dict(reversed(list(base.items()))))
    assert k != field_key({**base, "frequency": 301.0})
    assert k != field_key({**base, "grid": {"a": 2}})


def test_miss_then_hit_with_a_real_field(small_ocean, small_grid, tmp_path, monkeypatch):
    monkeypatch.setenv("BOT_ENV_CACHE_DIR", str(tmp_path))  # an empty cache of its own
    calls = []

    def counting_compute(*args):
        from bot_env.acoustics.pyram_solver import compute_field

        calls.append(args[2])
        return compute_field(*args)

    m1 = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, compute=counting_compute)
    f1 = m1.field(100.0)
    assert (m1.cache.misses, m1.cache.hits, len(calls)) == (1, 0, 1)
    m2 = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, compute=counting_compute)
    f2 = m2.field(100.0)
    assert (m2.cache.misses, m2.cache.hits, len(calls)) == (0, 1, 1)
    np.testing.assert_array_equal(f1.values, f2.values)
    # a different frequency is a different entry
    TransmissionLossModel(small_ocean, 120.0, grid=small_grid, compute=counting_compute).field(
        100.0
    )
    assert len(calls) == 2


@pytest.mark.parametrize("damage", ["truncate", "garbage", "flip"])
def test_corrupted_entry_is_detected_and_recomputed(tmp_path, damage):
    cache = FieldCache(tmp_path)
    path = cache.store("ab" * 32, synthetic_field())
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"not a field at all")
    else:  # same size, silently corrupted values: only the checksum can tell
        fld = synthetic_field()
        fld.values[3, 3] += 1.0
        meta_ok = TLField.load(path)
        np.savez(
            path,
            ranges=meta_ok.ranges,
            depths=meta_ok.depths,
            values=fld.values,
            meta=np.load(path)["meta"],
        )
    with pytest.warns(CorruptCacheWarning, match="recomputing"):
        got = cache.get_or_compute("ab" * 32, lambda: synthetic_field(1))
    np.testing.assert_array_equal(got.values, synthetic_field(1).values)
    assert cache.misses == 1
    # and the repaired entry is now a hit
    assert cache.load("ab" * 32) is not None


def _writer(root: str, seed: int, n: int) -> None:
    cache = FieldCache(root)
    fld = synthetic_field(seed)
    for _ in range(n):
        cache.store("cd" * 32, fld)


def test_concurrent_writers_never_leave_a_broken_entry(tmp_path):
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(str(tmp_path), s, 40)) for s in (1, 2)]
    for p in procs:
        p.start()
    cache = FieldCache(tmp_path)
    valid = {synthetic_field(1).checksum(), synthetic_field(2).checksum()}
    seen = 0
    while any(p.is_alive() for p in procs):
        fld = cache.load("cd" * 32)
        if fld is not None:
            assert fld.checksum() in valid
            seen += 1
    for p in procs:
        p.join()
        assert p.exitcode == 0
    assert cache.load("cd" * 32).checksum() in valid
    assert not list(tmp_path.rglob("*.tmp")), "temporary files left behind"
