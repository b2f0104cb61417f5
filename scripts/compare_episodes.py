"""Record seeded episodes of this code and compare two recordings, for refactors that keep numbers.

    python scripts/compare_episodes.py record --out new.npz [--seeds 6]
    PYTHONPATH=/path/to/old/tree python scripts/compare_episodes.py record --out old.npz
    python scripts/compare_episodes.py compare old.npz new.npz

``record`` plays, in every shipped scenario (and each TMA kernel where the scenario has a TMA),
``--seeds`` single-env episodes from seed 5000 with random feasible moves of a fixed generator,
and one 60-step run of a vector env of 4, and keeps every observation, reward and the info keys
below. ``compare`` says, per episode, whether the two recordings are identical bit for bit, and
otherwise the largest relative difference and where. An old tree is checked out with
``git worktree add /tmp/old REV``; ``PYTHONPATH`` makes ``import bot_env`` find it first.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

#: info keys kept per step (those every version of the env has)
KEYS = (
    "cost",
    "belief_mean",
    "belief_cov",
    "tma_mean",
    "tma_cov",
    "detected",
    "signal_excess",
    "tma_reinitializations",
    "action_mask",
)
SCENARIOS = ("scenario1", "scenario2", "scenario3", "scenario4", "scenario5")


def _keep(out: dict[str, np.ndarray], prefix: str, obs, reward, info) -> None:
    out[f"{prefix}/obs"] = np.asarray(obs)
    if reward is not None:
        out[f"{prefix}/reward"] = np.asarray(reward)
    for key in KEYS:
        if key in info:
            out[f"{prefix}/{key}"] = np.asarray(info[key], dtype=float)


def record(path: Path, seeds: int) -> None:
    """Play the episodes (see the module docstring) and write them to ``path`` (.npz)."""
    import bot_env  # noqa: F401  (the tree on PYTHONPATH, or this one)
    from bot_env.envs.bot_env import BOTEnv
    from bot_env.envs.vector_env import BOTVectorEnv

    out: dict[str, np.ndarray] = {}
    warnings.simplefilter("ignore")
    for sc in SCENARIOS:
        kernels = (
            ("filterpy", "numba") if sc in ("scenario3", "scenario4", "scenario5") else (None,)
        )
        for kernel in kernels:
            env = BOTEnv(sc, **({} if kernel is None else {"tma": {"kernel": kernel}}))
            for seed in range(seeds):
                rng = np.random.default_rng(seed)
                obs, info = env.reset(seed=5000 + seed)
                name, step, done = f"{sc}|{kernel}|{seed}", 0, False
                _keep(out, f"{name}|{step}", obs, None, info)
                while not done:
                    a = int(rng.choice(np.flatnonzero(info["action_mask"])))
                    obs, reward, done, _, info = env.step(a)
                    step += 1
                    _keep(out, f"{name}|{step}", obs, reward, info)
        venv = BOTVectorEnv(sc, num_envs=4)
        obs, info = venv.reset(seed=7000)
        rng = np.random.default_rng(1)
        _keep(out, f"{sc}|vector|0|0", obs, None, info)
        for step in range(1, 61):
            acts = np.array([rng.choice(np.flatnonzero(m)) for m in venv.action_masks()])
            obs, reward, _, _, info = venv.step(acts)
            _keep(out, f"{sc}|vector|0|{step}", obs, reward, info)
    np.savez_compressed(path, **out)
    print(f"wrote {len(out)} arrays to {path}")


def compare(a_path: Path, b_path: Path) -> int:
    """Print the per-episode comparison; the number of episodes that differ."""
    a, b = np.load(a_path), np.load(b_path)
    episodes: dict[str, list[str]] = {}
    for key in a.files:
        episodes.setdefault("|".join(key.split("|")[:3]), []).append(key)
    differ = 0
    for episode, keys in episodes.items():
        worst, where, same = 0.0, "", True
        for key in keys:
            if key not in b.files or a[key].shape != b[key].shape:
                same, worst, where = False, np.inf, key
                continue
            u, v = a[key].astype(float), b[key].astype(float)
            if np.array_equal(u, v, equal_nan=True):
                continue
            same = False
            d = np.atleast_1d(np.abs(u - v) / np.maximum(1.0, np.abs(u)))
            d[np.atleast_1d(np.isnan(u) & np.isnan(v))] = 0.0
            if np.nanmax(d) > worst:
                worst, where = float(np.nanmax(d)), key
        differ += not same
        print(
            f"{episode:32s} " + ("identical" if same else f"max rel. diff {worst:.2e} at {where}")
        )
    print(f"{len(episodes) - differ} of {len(episodes)} episodes identical")
    return differ


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="play and record the episodes")
    rec.add_argument("--out", type=Path, required=True)
    rec.add_argument("--seeds", type=int, default=6)
    cmp_ = sub.add_parser("compare", help="compare two recordings")
    cmp_.add_argument("a", type=Path)
    cmp_.add_argument("b", type=Path)
    args = parser.parse_args()
    if args.command == "record":
        record(args.out, args.seeds)
    else:
        compare(args.a, args.b)


if __name__ == "__main__":
    main()
