"""The start-up's env speed of this checkout against another commit's, measured in one run (not a test).

    python bench/bench_compare.py --base f1e8d60 [--rounds 3] [--out bench/results_compare.json]

A shared machine's load changes from minute to minute, so the two versions are measured in
alternating subprocesses (``--rounds`` each, the best of each counts): ``SlewCrane-v0`` through
``gymnasium.make`` (steps/s, resets included) and its native vector env at 1024 envs
(env-steps/s). The base commit is checked out into a temporary ``git worktree`` (removed after);
both run with this checkout's Python and packages.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
import gymnasium as gym, numpy as np
import crane_env
assert crane_env.__file__.startswith(sys.argv[1]), crane_env.__file__
env = gym.make("SlewCrane-v0"); env.reset(seed=0)
a = np.array([0.3], np.float32)
single = 0.0
for _ in range(7):
    t = time.perf_counter()
    for _ in range(20000):
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    single = max(single, 20000 / (time.perf_counter() - t))
v = gym.make_vec("SlewCrane-v0", num_envs=1024, vectorization_mode="vector_entry_point"); v.reset(seed=0)
A = np.full((1024, 1), 0.3, np.float32)
vector = 0.0
for _ in range(7):
    t = time.perf_counter()
    for _ in range(300):
        v.step(A)
    vector = max(vector, 300 * 1024 / (time.perf_counter() - t))
print(single, vector)
"""


def measure(src: Path) -> tuple[float, float]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE, str(src)],
        capture_output=True,
        text=True,
        check=True,
        cwd=tempfile.gettempdir(),
    )
    single, vector = (float(x) for x in out.stdout.split())
    return single, vector


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, help="the commit to compare against")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_compare.json")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base), args.base],
            check=True,
            capture_output=True,
        )
        try:
            runs: dict[str, list[tuple[float, float]]] = {"base": [], "this": []}
            for _ in range(args.rounds):
                runs["base"].append(measure(base))
                runs["this"].append(measure(ROOT))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)
    best = {k: (max(r[0] for r in v), max(r[1] for r in v)) for k, v in runs.items()}
    print(f"{'':10} {'single env [steps/s]':>22} {'vector env x1024 [env-steps/s]':>32}")
    for k, (s, v) in best.items():
        print(f"{k:10} {s:22,.0f} {v:32,.0f}")
    print(
        f"this / base: single {best['this'][0] / best['base'][0]:.3f}, vector "
        f"{best['this'][1] / best['base'][1]:.3f}"
    )
    args.out.write_text(json.dumps({"base": args.base, "rounds": runs, "best": best}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
