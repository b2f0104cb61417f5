"""The disk cache of TL fields: keys, atomic writes, corruption detection, concurrency."""

import multiprocessing as mp
import os
import shutil
import sys
import time
import warnings

import numpy as np
import pytest

from bot_env.acoustics.cache import (
    STALE_TEMP_SECONDS,
    CacheWriteWarning,
    CorruptCacheWarning,
    FieldCache,
    MismatchedCacheWarning,
    field_key,
)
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


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the XDG rule is Linux's")
def test_default_cache_location_is_the_platform_user_cache(tmp_path, monkeypatch):
    monkeypatch.delenv("BOT_ENV_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "bot_env"  # platformdirs follows XDG on Linux
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "bot_env"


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
    assert (m1.cache.misses, len(calls)) == (1, 1)
    m2 = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, compute=counting_compute)
    f2 = m2.field(100.0)
    assert (m2.cache.misses, len(calls)) == (0, 1)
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


# ---------------------------------------------------------------- the cache's edges (issue 6)
def test_an_unwritable_cache_keeps_the_field_in_memory(
    small_ocean, small_grid, tmp_path, monkeypatch
):
    """A cache folder that cannot be written (here: a file where the folder should be, which
    even root cannot write into) costs the disk copy, not the computed field."""
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("BOT_ENV_CACHE_DIR", str(blocker))
    calls = []

    def counting_compute(*args):
        from bot_env.acoustics.pyram_solver import compute_field

        calls.append(args[2])
        return compute_field(*args)

    model = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, compute=counting_compute)
    with pytest.warns(CacheWriteWarning, match="in memory"):
        fld = model.field(100.0)
    assert fld.frequency == 100.0 and len(calls) == 1
    assert model.field(100.0) is fld and len(calls) == 1  # kept in memory
    assert np.isfinite(model.loss(100.0, 200.0, 1000.0))


def test_a_read_only_cache_folder_is_not_fatal(tmp_path, monkeypatch):
    cache = FieldCache(tmp_path)
    sub = tmp_path / "ef"
    sub.mkdir()
    sub.chmod(0o555)
    if os.access(sub, os.W_OK):  # root ignores the mode: fail writes as a read-only mount does

        def read_only(*args, **kwargs):
            raise PermissionError(30, "Read-only file system")

        monkeypatch.setattr("bot_env.acoustics.cache.tempfile.mkstemp", read_only)
        monkeypatch.setattr("bot_env.acoustics.cache.os.access", lambda *args, **kw: False)
    try:
        with pytest.warns(CacheWriteWarning, match="in memory"):
            got = cache.get_or_compute("ef" * 32, lambda: synthetic_field(3))
        assert got.checksum() == synthetic_field(3).checksum()
        assert not list(sub.iterdir())  # no lock file, no entry, no temporary
    finally:
        sub.chmod(0o755)


def _slow_compute_once(root: str, log: str, start) -> None:
    def compute() -> TLField:
        with open(log, "a") as fh:
            fh.write("computed\n")
        time.sleep(0.5)
        return synthetic_field(7)

    start.wait()
    got = FieldCache(root).get_or_compute("12" * 32, compute)
    assert got.checksum() == synthetic_field(7).checksum()


def test_concurrent_processes_compute_a_new_field_once(tmp_path):
    ctx = mp.get_context("fork")
    start = ctx.Event()
    log = tmp_path / "calls.log"
    procs = [
        ctx.Process(target=_slow_compute_once, args=(str(tmp_path / "c"), str(log), start))
        for _ in range(3)
    ]
    for p in procs:
        p.start()
    start.set()
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    assert log.read_text().count("computed") == 1
    assert FieldCache(tmp_path / "c").load("12" * 32) is not None


def test_stale_temporaries_are_cleaned_when_the_cache_opens(tmp_path):
    folder = tmp_path / "ab"
    folder.mkdir()
    stale = folder / ".abababab-x1.tmp"
    fresh = folder / ".abababab-x2.tmp"
    entry = folder / f"{'ab' * 32}.npz"
    for p in (stale, fresh, entry):
        p.write_bytes(b"x")
    old = time.time() - 2 * STALE_TEMP_SECONDS
    os.utime(stale, (old, old))
    os.utime(entry, (old, old))  # an old entry is not a temporary
    FieldCache(tmp_path)
    assert not stale.exists()
    assert fresh.exists() and entry.exists()


def test_an_entry_under_another_key_is_recomputed(small_ocean, small_grid, tmp_path):
    """A 120 Hz field copied under the 100 Hz key is caught by its stored metadata."""
    cache = FieldCache(tmp_path)
    m100 = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=cache)
    m120 = TransmissionLossModel(small_ocean, 120.0, grid=small_grid, cache=cache)
    m120.field(100.0)
    wrong = cache.path_for(m120.key(100.0))
    target = cache.path_for(m100.key(100.0))
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(wrong, target)
    with pytest.warns(MismatchedCacheWarning, match=r"frequency.*120.*100.*recomputing"):
        got = m100.field(100.0)
    assert got.frequency == 100.0
    assert cache.misses == 2
    assert TLField.load(target).frequency == 100.0  # the entry is repaired
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fresh = TransmissionLossModel(
            small_ocean, 100.0, grid=small_grid, cache=FieldCache(tmp_path)
        )
        assert fresh.field(100.0).frequency == 100.0


# ------------------------------------------------ issue 24: dead writers, entries under another key
class _StallingField(TLField):
    """A field whose write stops half-way (a writer killed mid-write, once it is killed)."""

    def save(self, path) -> None:
        with open(path, "wb") as fh:
            fh.write(b"half a field")
        time.sleep(60)


def _stalled_writer(root: str) -> None:
    fld = synthetic_field(4)
    FieldCache(root).store("34" * 32, _StallingField(fld.ranges, fld.depths, fld.values, 1.0, 2.0))


def _open_cache(root: str) -> None:
    FieldCache(root)  # a process of its own: its first open sweeps the folder


def _temporaries(root) -> list:
    return sorted(root.rglob(".*.tmp"))


def test_a_killed_writers_temporary_is_removed_at_once_a_live_ones_is_kept(tmp_path):
    ctx = mp.get_context("fork")
    writer = ctx.Process(target=_stalled_writer, args=(str(tmp_path),))
    writer.start()
    deadline = time.monotonic() + 20
    while not _temporaries(tmp_path) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(_temporaries(tmp_path)) == 1, "the writer made no temporary file"
    try:
        sweeper = ctx.Process(target=_open_cache, args=(str(tmp_path),))
        sweeper.start()
        sweeper.join(20)
        assert sweeper.exitcode == 0
        assert len(_temporaries(tmp_path)) == 1, "a live writer's temporary was removed"
    finally:
        writer.kill()
        writer.join(20)
    FieldCache(tmp_path)  # this process's first open of the folder: the writer is dead
    assert not _temporaries(tmp_path), "a dead writer's temporary survived"


def test_temporaries_of_other_hosts_follow_the_age_rule(tmp_path):
    folder = tmp_path / "ab"
    folder.mkdir()
    other_old = folder / ".abababab-1@elsewhere~x1.tmp"
    other_new = folder / ".abababab-1@elsewhere~x2.tmp"
    for p in (other_old, other_new):
        p.write_bytes(b"x")
    old = time.time() - 2 * STALE_TEMP_SECONDS
    os.utime(other_old, (old, old))
    FieldCache(tmp_path)
    assert not other_old.exists()
    assert other_new.exists()  # another host's pid says nothing here: kept for an hour


def test_an_entry_copied_under_another_key_is_not_returned(tmp_path):
    cache = FieldCache(tmp_path)
    k1, k2 = "a1" * 32, "b2" * 32
    cache.store(k1, synthetic_field(1))
    target = cache.path_for(k2)
    target.parent.mkdir(parents=True)
    shutil.copy(cache.path_for(k1), target)
    with pytest.warns(MismatchedCacheWarning, match=rf"{target}.*recomputing"):
        assert cache.load(k2) is None  # no request: the stored key is checked all the same
    got = cache.get_or_compute(k2, lambda: synthetic_field(2))
    assert got.checksum() == synthetic_field(2).checksum()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.load(k2).checksum() == synthetic_field(2).checksum()
        assert cache.load(k1).checksum() == synthetic_field(1).checksum()


def test_a_stored_request_differing_from_the_asked_one_is_a_miss(tmp_path):
    """Two requests under one key (a hash collision): the stored request tells them apart even
    where the field's own metadata (none here) cannot."""
    cache = FieldCache(tmp_path)
    asked = {"frequency": 300.0, "source_depth": 50.0, "grid": {"a": 1}}
    key = field_key(asked)
    cache.get_or_compute(key, synthetic_field, request=asked)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.load(key, asked) is not None
    with pytest.warns(MismatchedCacheWarning, match="another grid"):
        assert cache.load(key, {**asked, "grid": {"a": 2}}) is None


def _legacy_entry(cache: FieldCache, key: str, fld: TLField) -> None:
    """An entry as the cache wrote it before issue 24: the field's file, no record of its key."""
    path = cache.path_for(key)
    path.parent.mkdir(parents=True, exist_ok=True)
    fld.save(path)


def test_an_old_entry_is_verified_by_the_key_its_metadata_rebuild(
    small_ocean, small_grid, tmp_path
):
    """Entries written before issue 24 stay hits: a field computed by PyRAM stores every part of
    its key, so the key is rebuilt from them; under another key's name it is a miss."""
    cache = FieldCache(tmp_path)
    model = TransmissionLossModel(small_ocean, 100.0, grid=small_grid, cache=cache)
    parts = model.key_parts(50.0)
    fld = synthetic_field(5)
    metadata = {
        "ocean": small_ocean.name,
        "ocean_key": parts["ocean"],
        "grid": parts["grid"],
        "settings_requested": parts["settings"],
        "pyram_version": parts["pyram"],
        "algorithm_version": parts["algorithm"],
    }
    old = TLField(fld.ranges, fld.depths, fld.values, 50.0, 100.0, 0.0, metadata)
    _legacy_entry(cache, model.key(50.0), old)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.load(model.key(50.0)).checksum() == fld.checksum()
        assert model.field(50.0).checksum() == fld.checksum()
    assert cache.misses == 0
    _legacy_entry(cache, "c3" * 32, old)
    with pytest.warns(MismatchedCacheWarning, match="recomputing"):
        assert cache.load("c3" * 32) is None


def test_an_old_entry_that_cannot_be_verified_is_a_miss_without_a_request(tmp_path):
    cache = FieldCache(tmp_path)
    _legacy_entry(cache, "d4" * 32, synthetic_field(6))  # no metadata to rebuild a key from
    with pytest.warns(MismatchedCacheWarning, match="no record of its key.*recomputing"):
        assert cache.load("d4" * 32) is None
    _legacy_entry(cache, "d4" * 32, synthetic_field(6))
    with warnings.catch_warnings():  # with a request: checked on what it stores, as before
        warnings.simplefilter("error")
        assert cache.load("d4" * 32, {"frequency": 300.0, "source_depth": 50.0}) is not None
