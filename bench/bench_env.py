"""Benchmark of the environments against Gymnasium's own (not a test), all in one run.

* single env through ``gymnasium.make`` (wrappers included): ``SlewCrane-v0`` (the issue's bars) and
  ``SlewCrane-v1`` (the aligned reward's account) vs ``Acrobot-v1``
  (RK4 too) and ``CartPole-v1``, steps/s including the resets;
* native vector env through ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``:
  ``SlewCrane-v0`` vs ``CartPole-v1``'s vector env at 1024 and 4096 envs, env-steps/s including
  the autoresets (``SlewCraneRandom-v0`` and the SB3 adapter for information). The two are
  measured in alternating bursts of ``--burst`` steps (the best burst counts), so that both see
  the same load on a shared machine and their ratio is stable.

Targets (the issue): single env >= 2x Acrobot-v1 (aim: CartPole-v1's rate); vector env >= CartPole's
vector rate at 1024 envs. Prints a table and writes ``bench/results_env.json``. Usage::

    python bench/bench_env.py [--steps 20000] [--vec-steps 800] [--repeats 3] [--burst 50] \\
        [--out bench/results_env.json]

The machine's other load disturbs the numbers: every rate is the best of ``--repeats`` runs (of
bursts, for the vector envs); pin the process to one core (``taskset -c 1``) on a busy machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import crane_env  # noqa: F401  (registers the envs)

SINGLE = ("SlewCrane-v0", "SlewCrane-v1", "Acrobot-v1", "CartPole-v1")
VECTOR_SIZES = (1024, 4096)


def single_rate(env_id: str, steps: int, repeats: int, action=None) -> float:
    """Steps/s of ``gymnasium.make(env_id)`` with pre-drawn random actions, or ``action`` held
    (resets included), the best of ``repeats``."""
    env = gym.make(env_id)
    env.action_space.seed(0)
    actions = [env.action_space.sample() if action is None else action for _ in range(1000)]
    env.reset(seed=0)
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(steps):
            _, _, terminated, truncated, _ = env.step(actions[k % 1000])
            if terminated or truncated:
                env.reset()
        best = max(best, steps / (time.perf_counter() - t0))
    env.close()
    return best


def best_rate(step, batch: int, steps: int, repeats: int) -> float:
    """Env-steps/s of ``step(k)`` called ``steps`` times for ``batch`` envs: the best of ``repeats`` runs."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(steps):
            step(k)
        best = max(best, batch * steps / (time.perf_counter() - t0))
    return best


def vector_rates(
    env_ids: tuple[str, ...], num_envs: int, steps: int, repeats: int, burst: int
) -> dict[str, float]:
    """Env-steps/s of the native vector envs ``env_ids`` (autoresets included), measured in turns:
    bursts of ``burst`` steps of each env in a row, ``repeats * steps / burst`` rounds; the best
    burst of each env counts (so that the envs compared see the same load)."""
    runs = []
    for env_id in env_ids:
        envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
        envs.action_space.seed(0)
        actions = [envs.action_space.sample() for _ in range(16)]
        envs.reset(seed=0)
        for k in range(10):  # warm-up
            envs.step(actions[k % 16])
        runs.append((env_id, envs, actions))
    best = dict.fromkeys(env_ids, 0.0)
    for _ in range(max(1, repeats * steps // burst)):
        for env_id, envs, actions in runs:
            rate = best_rate(lambda k, e=envs, a=actions: e.step(a[k % 16]), num_envs, burst, 1)
            best[env_id] = max(best[env_id], rate)
    for _, envs, _ in runs:
        envs.close()
    return best


def sb3_rate(num_envs: int, steps: int, repeats: int) -> float:
    """Env-steps/s of :class:`crane_env.vector_env.SlewCraneSB3VecEnv` (SB3's VecEnv API)."""
    from crane_env.vector_env import SlewCraneSB3VecEnv

    venv = SlewCraneSB3VecEnv(num_envs, seed=0)
    venv.reset()
    a = np.random.default_rng(0).uniform(-1, 1, (16, num_envs, 1)).astype(np.float32)
    return best_rate(lambda k: venv.step(a[k % 16]), num_envs, steps, repeats)


def run(steps: int, vec_steps: int, repeats: int, burst: int = 50) -> dict:
    single = {env_id: single_rate(env_id, steps, repeats) for env_id in SINGLE}
    vector = {}
    for n in VECTOR_SIZES:
        vector[n] = vector_rates(
            ("SlewCrane-v0", "SlewCrane-v1", "CartPole-v1"), n, vec_steps, repeats, burst
        )
        vector[n].update(vector_rates(("SlewCraneRandom-v0",), n, max(vec_steps // 4, burst), repeats, burst))
    sb3 = {n: sb3_rate(n, max(vec_steps // 4, 100), repeats) for n in (16, 1024)}
    s = single["SlewCrane-v0"]
    ratios = {
        "single_vs_acrobot": s / single["Acrobot-v1"],
        "single_vs_cartpole": s / single["CartPole-v1"],
        **{f"vector_{n}_vs_cartpole": v["SlewCrane-v0"] / v["CartPole-v1"] for n, v in vector.items()},
        "single_v1_vs_cartpole": single["SlewCrane-v1"] / single["CartPole-v1"],
        **{f"vector_{n}_v1_vs_cartpole": v["SlewCrane-v1"] / v["CartPole-v1"] for n, v in vector.items()},
    }
    targets = {
        "single >= 2x Acrobot-v1": ratios["single_vs_acrobot"] >= 2.0,
        "single >= CartPole-v1 (aim)": ratios["single_vs_cartpole"] >= 1.0,
        "vector(1024) >= CartPole vector(1024)": ratios["vector_1024_vs_cartpole"] >= 1.0,
    }
    return {
        "single_steps_per_s": single,
        "vector_env_steps_per_s": {str(n): v for n, v in vector.items()},
        "sb3_vecenv_env_steps_per_s": {str(n): v for n, v in sb3.items()},
        "ratios": ratios,
        "targets_met": targets,
        "settings": {"steps": steps, "vec_steps": vec_steps, "repeats": repeats, "burst": burst},
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "gymnasium": gym.__version__,
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_avg": os.getloadavg() if hasattr(os, "getloadavg") else None,
            "cpu_affinity": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
        },
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="single-env steps per run")
    ap.add_argument("--vec-steps", type=int, default=800, help="vector-env steps per run (2 episodes)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per measurement (the best counts)")
    ap.add_argument("--burst", type=int, default=50, help="vector-env steps per turn (the best turn counts)")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("results_env.json"))
    args = ap.parse_args(argv)
    res = run(args.steps, args.vec_steps, args.repeats, args.burst)
    print(f"{'single env (gymnasium.make)':<40}{'steps/s':>14}")
    for env_id, r in res["single_steps_per_s"].items():
        print(f"  {env_id:<38}{r:>14,.0f}")
    print(f"{'native vector env (make_vec)':<40}{'env-steps/s':>14}")
    for n, rates in res["vector_env_steps_per_s"].items():
        for env_id, r in rates.items():
            print(f"  {env_id + ' x ' + n:<38}{r:>14,.0f}")
    for n, r in res["sb3_vecenv_env_steps_per_s"].items():
        print(f"  {'SlewCraneSB3VecEnv x ' + n:<38}{r:>14,.0f}")
    print("ratios: " + ", ".join(f"{k} {v:.2f}" for k, v in res["ratios"].items()))
    for name, ok in res["targets_met"].items():
        print(f"  target {name}: {'met' if ok else 'NOT met'}")
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
