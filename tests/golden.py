"""Reference trajectories of every env id, recorded before the one-definition core (issue 21).

``python tests/golden.py`` writes ``tests/data/golden_v0.npz``; ``tests/test_golden.py`` replays the
same seeds and actions and checks that observations, rewards, terminations, truncations and infos
are unchanged. Each case: a seed, seeded uniform actions, the single env through ``gymnasium.make``
and the native vector env (3 envs, next-step autoreset) through ``gymnasium.make_vec``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import crane_env  # noqa: F401  (registers the envs)

PATH = Path(__file__).resolve().parent / "data" / "golden_v0.npz"
INFO = ("d_g", "d_p", "M", "Mc", "crane_speed", "time")
#: (env id, make kwargs, single-env steps, vector-env steps)
CASES = (
    ("SlewCrane-v0", {}, 420, 410),
    ("SlewCraneRandom-v0", {}, 420, 410),
    ("SlewCraneInformed-v0", {"sensors": "realistic"}, 420, 410),
    ("SlewCraneStop-v0", {}, 420, 410),
    ("SlewCraneStopRandom-v0", {"sensors": "realistic"}, 420, 410),
    ("SlewCraneStopInformed-v0", {}, 420, 410),
    ("SlewCraneMove-v0", {}, 1250, 300),
    ("SlewCraneMove-v0", {"target_angle": 90, "overspeed_trip": 0.02}, 1250, 300),
    ("SlewCraneMoveRandom-v0", {}, 1250, 300),
    ("SlewCraneMoveInformed-v0", {"sensors": "realistic"}, 1250, 300),
    ("SlewCrane-v0", {"pump": True}, 420, 410),  # bang-bang at the pendulum's frequency: the sway limit
    ("SlewCraneStopRandom-v0", {"pump": True}, 420, 410),
)


def _actions(seed: int, n: int, shape: tuple[int, ...], pump: bool = False) -> np.ndarray:
    """Smooth-ish random actions around the holding torque (long enough episodes, some trips), or
    (``pump``) full torque switched at the slow pendulum mode's frequency (1.08 rad/s)."""
    if pump:
        t = 0.05 * np.arange(n).reshape((n,) + (1,) * len(shape))
        return np.broadcast_to(np.sign(np.sin(1.08 * t)) + 0.0, (n, *shape)).astype(np.float32)
    rng = np.random.default_rng(seed)
    a = np.cumsum(rng.normal(0.0, 0.15, (n, *shape)), axis=0)
    return np.clip(0.14 + 0.6 * np.tanh(a), -1.0, 1.0).astype(np.float32)


def _run(env, actions, seed: int, autoreset: bool) -> dict[str, np.ndarray]:
    """Reset ``env`` with ``seed``, step it with ``actions`` and record every step (``autoreset``: reset
    a single env whose episode ended; a vector env resets its own)."""
    obs, info = env.reset(seed=seed)
    rec = {"obs": [obs], "rew": [], "term": [], "trunc": [], "info": [[info[k] for k in INFO]]}
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        for key, value in (("obs", obs), ("rew", r), ("term", term), ("trunc", trunc)):
            rec[key].append(value)
        rec["info"].append([info[k] for k in INFO])
        if autoreset and (term or trunc):
            obs, info = env.reset()
            rec["obs"].append(obs)
            rec["info"].append([info[k] for k in INFO])
    return {k: np.array(v) for k, v in rec.items()}


def single(env_id: str, kwargs: dict, steps: int, seed: int) -> dict[str, np.ndarray]:
    kwargs = dict(kwargs)
    pump = kwargs.pop("pump", False)
    env = gym.make(env_id, disable_env_checker=True, **kwargs)
    return _run(env, _actions(seed, steps, (1,), pump), seed, autoreset=True)


def vector(env_id: str, kwargs: dict, steps: int, seed: int) -> dict[str, np.ndarray]:
    kwargs = dict(kwargs)
    pump = kwargs.pop("pump", False)
    envs = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    return _run(envs, _actions(seed + 1, steps, (3, 1), pump), seed, autoreset=False)


def record() -> dict[str, np.ndarray]:
    out = {}
    for i, (env_id, kwargs, n1, n3) in enumerate(CASES):
        for kind, fn, n in (("single", single, n1), ("vector", vector, n3)):
            for k, v in fn(env_id, kwargs, n, 100 + i).items():
                out[f"{i}/{kind}/{k}"] = v
    return out


if __name__ == "__main__":
    data = record()
    PATH.parent.mkdir(exist_ok=True)
    np.savez_compressed(PATH, **data)
    print(f"wrote {PATH} ({PATH.stat().st_size / 1e3:.0f} kB, {len(data)} arrays)", file=sys.stderr)
