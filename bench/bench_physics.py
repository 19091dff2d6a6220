"""Benchmark of the physics core (not a test): RK4 substeps, the affine-map control step, the paper's start.

Measures, on the torque-controlled drive's plant (spec §3, 9 states):

* plain RK4 substeps per second (``rk4_step`` on ``torque_drive_rhs``) for 1 and 1024 batched states;
* the precomputed affine-map control step (``TorqueDrivePlant.step``: 10 substeps of 5 ms in one
  matrix product) per second for 1 and 1024 states;
* wall time of the 30 s direct-start reproduction: the simulation alone and ``reproduce_paper``
  (simulation + CSV + figures).

Prints a table and writes ``bench/results_physics.json``. Usage::

    python bench/bench_physics.py [--seconds 1.0] [--out bench/results_physics.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from crane_env import CraneParams, rk4_step, simulate_direct_start, torque_drive_plant
from crane_env import dynamics as dyn
from crane_env.paper import reproduce_paper

BATCHES = (1, 1024)


def rate(fn: Callable[[], object], seconds: float, repeats: int = 3) -> float:
    """Calls per second of ``fn``: the best of ``repeats`` runs of ~``seconds/repeats`` s each."""
    fn()  # warm-up
    n = 1
    while True:  # calibrate the number of calls per run
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt > 0.05:
            break
        n *= 4
    n = max(1, int(n * seconds / repeats / dt))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


def wall_time(fn: Callable[[], object], repeats: int = 3) -> float:
    """Best wall time of ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def run(seconds: float) -> dict:
    p = CraneParams()
    plant = torque_drive_plant(p)
    h = plant.affine.h
    rows = []
    for batch in BATCHES:
        shape = () if batch == 1 else (batch,)
        x = dyn.initial_state(p, "torque", shape)
        u = np.full(shape, 0.5 * p.M_max)
        # (x, u bound as defaults: each lambda is timed in its own iteration, B023)
        r_rk4 = rate(lambda x=x, u=u: rk4_step(dyn.torque_drive_rhs, x, h, u, p), seconds)
        r_aff = rate(lambda x=x, u=u: plant.step(x, u), seconds)
        rows.append(("rk4_substep", batch, r_rk4, r_rk4 * batch))
        rows.append(("affine_control_step", batch, r_aff, r_aff * batch))
    with tempfile.TemporaryDirectory() as tmp:
        t_sim = wall_time(lambda: simulate_direct_start(p, 30.0, 1e-3))
        t_paper = wall_time(lambda: reproduce_paper(tmp), repeats=2)
    return {
        "rates": [{"what": w, "batch": b, "calls_per_s": c, "state_steps_per_s": s} for w, b, c, s in rows],
        "direct_start_30s": {"simulate_s": t_sim, "reproduce_paper_s": t_paper, "rk4_steps": 30000},
        "notes": {
            "rk4_substep": (
                f"rk4_step(torque_drive_rhs) with h = {h} s, one call = one substep of the whole batch"
            ),
            "affine_control_step": (
                f"TorqueDrivePlant.step: {plant.n_sub} RK4 substeps ({plant.dt} s) as one affine map"
            ),
            "direct_start_30s": (
                "simulate_direct_start(p, 30, 1e-3) alone, and reproduce_paper (+ CSV + 8 PNGs)"
            ),
        },
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
        },
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="time budget per rate measurement [s]")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("results_physics.json"))
    args = ap.parse_args(argv)
    res = run(args.seconds)
    print(f"{'measurement':<22}{'batch':>6}{'calls/s':>14}{'state-steps/s':>16}")
    for r in res["rates"]:
        print(f"{r['what']:<22}{r['batch']:>6}{r['calls_per_s']:>14,.0f}{r['state_steps_per_s']:>16,.0f}")
    d = res["direct_start_30s"]
    print(
        f"direct start 30 s @ 1 ms: simulate {d['simulate_s']:.2f} s, reproduce_paper "
        f"{d['reproduce_paper_s']:.2f} s"
    )
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
