"""Where the single env's step spends its time (issue 21's speed bar; not a test).

Times ``gymnasium.make(ENV).step`` (its wrappers included) against ``CartPole-v1``'s, then again with
one of the step's parts replaced by a constant of its kind (the compiled call of the step's
definitions, :func:`crane_env.core.kernels.step_env`: reward, account, observation, ends; the info;
the action's check), and prints what each costs: the step's time less the time without it. The
replacements are made on the module names :mod:`crane_env.env` calls, so the step's code is the
shipped one; the numbers are microseconds per step, the best of ``--repeats`` runs.

    taskset -c 1 python bench/bench_step_cost.py [--env SlewCrane-v0] [--steps 50000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from unittest import mock

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import crane_env  # noqa: F401  (registers the envs)
import crane_env.env as env_module
from bench_env import single_rate  # (bench/ is the script's folder, on sys.path)
from crane_env.core import kernels


def step_time(env_id: str, action, steps: int, repeats: int) -> float:
    """Microseconds per ``step`` of ``gymnasium.make(env_id)`` holding ``action`` (resets included), the
    best of ``repeats`` (:func:`bench_env.single_rate`)."""
    return 1e6 / single_rate(env_id, steps, repeats, action=action)


@contextlib.contextmanager
def without(name: str) -> Iterator[None]:
    """A context of the step with the part ``name`` replaced by a constant of its kind
    (:func:`unittest.mock.patch.object` on the names :mod:`crane_env.env` calls)."""
    info = {"d_g": np.float64(0.0)}
    patches = {
        "compiled step (reward, account, observation, ends)": (
            kernels,
            "step_env",
            lambda row, prog, c, k, obs: (0.5, False, False, True),
        ),
        "info": (env_module, "step_info", lambda *a: dict(info)),
        "action check": (env_module, "action_value", lambda a: 0.3),
    }
    owner, attr, value = patches[name]
    with mock.patch.object(owner, attr, value):
        yield


PARTS = ("compiled step (reward, account, observation, ends)", "info", "action check")


def main(argv: list[str] | None = None) -> int:
    """Print the table."""
    from agents.cli import positive_int
    from agents.evaluation import env_ids

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="SlewCrane-v0", choices=env_ids(), help="env id (default SlewCrane-v0)")
    ap.add_argument("--steps", type=positive_int, default=50_000, help="steps per run")
    ap.add_argument("--repeats", type=positive_int, default=5, help="runs of each, in turns; the best counts")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    action = np.array([0.3], np.float32)
    timed = lambda env_id, act: step_time(env_id, act, args.steps, 1)  # noqa: E731
    full = cart = float("inf")
    parts = list(PARTS)
    best = dict.fromkeys(parts, float("inf"))
    for _ in range(args.repeats):  # (in turns: each sees the same load)
        full, cart = min(full, timed(args.env, action)), min(cart, timed("CartPole-v1", np.int64(1)))
        for name in parts:
            with without(name):
                best[name] = min(best[name], timed(args.env, action))
    print(f"| part of {args.env}'s step | us per step |\n|---|---:|")
    print(f"| the whole step (gymnasium.make, wrappers included) | {full:.2f} |")
    rest = full
    for name in parts:
        rest -= full - best[name]
        print(f"| {name} | {full - best[name]:.2f} |")
    print(f"| the rest (RK4 map product, recording, wrappers) | {rest:.2f} |")
    print(f"| CartPole-v1's whole step | {cart:.2f} |")
    print(f"ratio (CartPole's time / the env's): {cart / full:.2f}")
    return 0


if __name__ == "__main__":
    from agents.cli import run_main

    raise SystemExit(run_main("bench_step_cost.py", main))
