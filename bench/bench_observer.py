"""The full-state baselines with realistic sensors, with and without their Kalman filter (not a test).

``lqr`` and ``tracking`` (:mod:`agents.baselines`) on the spec §9 realistic sensors, three ways:
``ideal`` (ideal sensors: the reference), ``raw`` (realistic sensors, the state read off the
noisy, late observation as it is: ``observer=False``), ``observer`` (realistic sensors and the
steady-state Kalman filter, :mod:`agents.baselines.observer`, its default process noise) and
``observer-swing`` (the same with ``process_noise={"swing": 0.3}``: more trust in the rope angle
readings, for designs that do not know the ropes), each on

* ``nominal``: the nominal plant (``SlewCrane-v0`` / ``SlewCraneStop-v0``, reset seed 0);
* ``blind``: ``--plants`` plants of ``SlewCraneRandom-v0`` (reset seeds ``--seed`` on), the
  controllers designed for the nominal plant;
* ``informed``: the same plants through ``SlewCraneInformed-v0`` (same seeds: the same plants and
  sensor noise), the controllers designed from ``env.unwrapped.measured_params`` after the reset.

Every run goes through :func:`agents.evaluation.evaluate_controller` (the task's 40 s horizon,
every RK4 substep); per run: ``time_to_usable``, its ratio to the plant's own LP limit
(:func:`agents.baselines.lp_limit`), the torque-rate integral. Per case: the usable fraction, the
median and 90th percentile (nearest rank) of the ratio over the plants (a plant where the controller is never
usable counts as infinitely slow: ``null`` when the percentile falls on one) and the median
torque-rate integral. ``--sweep`` adds the process-noise grid the filter's default was chosen
on (plants of seeds 100-111, disjoint from the default ``--seed 1000``); ``--linear`` the
spectral radius of the linearised blind LQR start-up loop (nominal design, one period of delay,
no saturation) on 60 plants of SlewCraneRandom-v0 (seeds 100-159): full state, the exact delayed
state predicted by the design model, and the Kalman filter for several ``swing`` values. Prints
markdown tables and writes ``bench/results_observer.json``. Usage::

    python bench/bench_observer.py [--plants 20] [--seed 1000] [--tasks start stop] [--sweep] [--linear] \\
        [--out ...]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import crane_env  # noqa: F401  (registers the envs)
from agents.baselines import lp_limit, make_baseline
from agents.baselines.linear import Z_BETA_D, relative_model
from agents.evaluation import evaluate_controller
from crane_env import CONTROL_DT, DEFAULT_PARAMS
from crane_env.tasks import make_task

CONTROLLERS = ("lqr", "tracking")
#: variant -> (sensors, observer, process noise)
VARIANTS = {
    "ideal": ("ideal", None, None),
    "raw": ("realistic", False, None),
    "observer": ("realistic", None, None),
    "observer-swing": ("realistic", None, {"swing": 0.3}),
}
#: The process-noise grid of ``--sweep`` and its plants.
SWEEP_TORQUE = (0.002, 0.01)  # (the default: 0.002, 0.01)
SWEEP_RATE = (0.01, 0.03, 0.1)
SWEEP_SEEDS = tuple(range(100, 112))


def env_ids(task: str) -> dict[str, str]:
    t = make_task(task)
    return {"nominal": t.env_id, "blind": t.random_env_id(), "informed": t.informed_env_id()}


def draw_plants(task: str, seeds) -> list[dict]:
    """The plants of ``seeds`` (true and measured) through the task's informed env; checks that the
    random env draws the same plant from the same seed."""
    ids = env_ids(task)
    out = []
    for s in seeds:
        env = gym.make(ids["informed"], sensors="realistic")
        env.reset(seed=int(s))
        plant, measured = env.unwrapped.params, env.unwrapped.measured_params
        env.close()
        blind = gym.make(ids["blind"])
        blind.reset(seed=int(s))
        assert blind.unwrapped.params == plant, "the random and the informed env must draw the same plant"
        blind.close()
        out.append(
            {"seed": int(s), "plant": plant, "measured": measured, "limit": lp_limit(plant, task=task)[0]}
        )
    return out


def run(
    name: str,
    design,
    task: str,
    case: str,
    seed: int,
    sensors: str,
    observer,
    limit: float,
    process_noise=None,
) -> dict:
    """One episode's figures."""
    t = make_task(task)
    c = make_baseline(
        name, design, task=task, sensors=sensors, observer=observer, process_noise=process_noise
    )
    env_id = env_ids(task)[case]
    _, m = evaluate_controller(
        c,
        None,
        t.horizon(DEFAULT_PARAMS, DEFAULT_PARAMS.omega_star, 0.0),
        env_id=env_id,
        seed=seed,
        sensors=sensors,
    )
    ttu = m["time_to_usable"]
    return {
        "time_to_usable": ttu,
        "ratio": None if ttu is None else ttu / limit,
        "torque_rate_integral": m["torque_rate_integral"],
    }


def summary(runs: list[dict]) -> dict:
    """Usable fraction, median / 90th percentile of the ratio (never usable: infinite), median torque-rate
    integral."""
    r = np.array([np.inf if x["ratio"] is None else x["ratio"] for x in runs])

    def pct(q: float) -> float | None:
        # (nearest rank: an infinite one stays infinite)
        v = float(np.percentile(r, q, method="inverted_cdf"))
        return round(v, 3) if np.isfinite(v) else None

    return {
        "usable_fraction": round(float(np.mean(np.isfinite(r))), 3),
        "median_ratio": pct(50),
        "p90_ratio": pct(90),
        "median_torque_rate_integral": float(np.median([x["torque_rate_integral"] for x in runs])),
    }


def measure(task: str, plants: list[dict], variants=VARIANTS) -> dict:
    """Every controller, variant and case of ``task``: per-plant runs and their summaries."""
    nominal_limit = lp_limit(DEFAULT_PARAMS, task=task)[0]
    out: dict = {
        "nominal_lp_limit_s": nominal_limit,
        "plants": [
            {
                "seed": p["seed"],
                "lp_limit_s": p["limit"],
                **{k: getattr(p["plant"], k) for k in ("m", "m1", "l", "l1", "rho", "c")},
            }
            for p in plants
        ],
        "results": {},
    }
    for name, (variant, spec) in itertools.product(CONTROLLERS, variants.items()):
        res = {"nominal": run(name, None, task, "nominal", 0, *spec[:2], nominal_limit, spec[2])}
        for case in ("blind", "informed"):
            runs = [
                run(
                    name,
                    None if case == "blind" else p["measured"],
                    task,
                    case,
                    p["seed"],
                    *spec[:2],
                    p["limit"],
                    spec[2],
                )
                for p in plants
            ]
            res[case] = {"summary": summary(runs), "runs": runs}
        out["results"][f"{name}/{variant}"] = res
    return out


def table(task: str, r: dict) -> str:
    fmt = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
    lines = [
        f"### {task} (nominal LP limit {r['nominal_lp_limit_s']:.2f} s; {len(r['plants'])} plants)",
        "",
        "| controller | nominal ttu [s] | nominal TRI [MN m] | blind usable | blind median / p90 ratio | "
        "blind TRI [MN m] | informed usable | informed median / p90 ratio | informed TRI [MN m] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for key, res in r["results"].items():
        n, b, i = res["nominal"], res["blind"]["summary"], res["informed"]["summary"]
        lines.append(
            f"| {key} | {fmt(n['time_to_usable'], '.2f')} | {n['torque_rate_integral'] / 1e6:.2f} | "
            f"{b['usable_fraction']:.2f} | {fmt(b['median_ratio'], '.2f')} / {fmt(b['p90_ratio'], '.2f')} | "
            f"{b['median_torque_rate_integral'] / 1e6:.2f} | {i['usable_fraction']:.2f} | "
            f"{fmt(i['median_ratio'], '.2f')} / {fmt(i['p90_ratio'], '.2f')} | "
            f"{i['median_torque_rate_integral'] / 1e6:.2f} |"
        )
    return "\n".join(lines)


def sweep() -> list[dict]:
    """The process-noise grid on the start-up (:data:`SWEEP_TORQUE` x :data:`SWEEP_RATE`, plants
    :data:`SWEEP_SEEDS`)."""
    plants = draw_plants("start", SWEEP_SEEDS)
    rows = []
    for tq, rate in itertools.product(SWEEP_TORQUE, SWEEP_RATE):
        r = measure("start", plants, {"observer": ("realistic", None, {"torque": tq, "rate": rate})})
        rows.append(
            {
                "process_noise": {"torque": tq, "rate": rate},
                **{
                    k: {
                        "nominal": v["nominal"],
                        "blind": v["blind"]["summary"],
                        "informed": v["informed"]["summary"],
                    }
                    for k, v in r["results"].items()
                },
            }
        )
    return rows


def lqg_radius(
    K: np.ndarray, plant, F: np.ndarray, B: np.ndarray, LC: np.ndarray, dt: float = CONTROL_DT
) -> float:
    """The spectral radius of the linearised LQR start-up loop on ``plant`` with one period of delay:
    the estimate ``s_k = F post + B u_(k-1)``, ``post = (I - LC) s_(k-1) + LC z_(k-1)`` (the filter's
    update on the delayed reading of the true ``z``; ``LC = I``: the delayed state read exactly),
    ``u_k = -K (s_k, xi_k)``, ``xi+ = xi + dt s_k[beta']``; the state
    ``(z, z_(k-1), s_(k-1), u_(k-1), xi)``."""
    m = relative_model(plant, None, dt)
    n = 8
    z, zp, sp, up, xi = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n), 3 * n, 3 * n + 1
    S = np.zeros((n, 3 * n + 2))  # s_k as a row combination of the loop's state
    S[:, sp], S[:, zp], S[:, up] = F @ (np.eye(n) - LC), F @ LC, B
    u = -K[:n] @ S
    u[xi] -= K[n]
    M = np.zeros((3 * n + 2, 3 * n + 2))
    M[z, z] = m.F
    M[z] += np.outer(m.g, u)
    M[zp, z] = np.eye(n)
    M[sp] = S
    M[up] = u
    M[xi, xi] = 1.0
    M[xi] += dt * S[Z_BETA_D]
    return float(np.max(np.abs(np.linalg.eigvals(M))))


LINEAR_SEEDS = tuple(range(100, 160))
LINEAR_SWING = (0.0, 0.3, 1.0, 3.0)


def linear() -> dict:
    """How many of the :data:`LINEAR_SEEDS` plants leave the linearised blind LQR start-up loop
    unstable (spectral radius above 1), per way of estimating the state (see the module docstring)."""
    lqr = make_baseline("lqr")
    K, w = lqr.K, DEFAULT_PARAMS.omega_star
    plants = [p["plant"] for p in draw_plants("start", LINEAR_SEEDS)]
    m = relative_model(DEFAULT_PARAMS, w, CONTROL_DT)
    full = []
    for p in plants:  # full state, no delay: z+ = (F - g K) z - g K_xi xi
        mp = relative_model(p, None, CONTROL_DT)
        M = np.zeros((9, 9))
        M[:8, :8], M[:8, 8] = mp.F - np.outer(mp.g, K[:8]), -mp.g * K[8]
        M[8, 8], M[8, Z_BETA_D] = 1.0, CONTROL_DT
        full.append(float(np.max(np.abs(np.linalg.eigvals(M)))))
    rows = {
        "full state": full,
        "delayed state, predicted": [lqg_radius(K, p, m.F, m.g, np.eye(8)) for p in plants],
    }
    for swing in LINEAR_SWING:
        ob = make_baseline("lqr", sensors="realistic", process_noise={"swing": swing}).observer
        rows[f"kalman filter, swing={swing:g}"] = [lqg_radius(K, p, ob.A, ob.B, ob.L @ ob.C) for p in plants]
    return {
        k: {"unstable": int(np.sum(np.array(v) > 1.0)), "of": len(v), "worst_radius": round(max(v), 5)}
        for k, v in rows.items()
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=20, help="plants of the random envs")
    ap.add_argument("--seed", type=int, default=1000, help="reset seed of the first plant")
    ap.add_argument("--tasks", nargs="+", default=["start", "stop"], choices=["start", "stop"])
    ap.add_argument("--sweep", action="store_true", help="also the process-noise grid (the default's choice)")
    ap.add_argument("--linear", action="store_true", help="also the linearised blind loops' stability")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("results_observer.json"))
    args = ap.parse_args(argv)
    if args.plants < 1:
        ap.error("--plants must be at least 1")
    if args.seed < 0:
        ap.error("--seed must be >= 0")
    t0 = time.perf_counter()
    results: dict = {"seeds": [args.seed, args.seed + args.plants - 1]}
    for task in args.tasks:
        results[task] = measure(task, draw_plants(task, range(args.seed, args.seed + args.plants)))
        print(table(task, results[task]) + "\n", flush=True)
    if args.sweep:
        results["sweep"] = sweep()
        print(
            "| process noise (torque, rate) | controller | nominal ttu [s] | nominal TRI [MN m] "
            "| blind usable | blind median ratio | informed usable | informed median ratio |"
        )
        print("|---|---|---:|---:|---:|---:|---:|---:|")
        for row in results["sweep"]:
            pn = row["process_noise"]
            for key in (k for k in row if k != "process_noise"):
                v = row[key]
                print(
                    f"| {pn['torque']}, {pn['rate']} | {key} | {v['nominal']['time_to_usable']} | "
                    f"{v['nominal']['torque_rate_integral'] / 1e6:.2f} | {v['blind']['usable_fraction']:.2f} "
                    f"| {v['blind']['median_ratio']} | {v['informed']['usable_fraction']:.2f} "
                    f"| {v['informed']['median_ratio']} |"
                )
    if args.linear:
        results["linear"] = linear()
        print(
            "\n| blind LQR start-up, linearised | unstable plants | worst spectral radius |\n|---|---:|---:|"
        )
        for k, v in results["linear"].items():
            print(f"| {k} | {v['unstable']} of {v['of']} | {v['worst_radius']} |")
    results["wall_s"] = round(time.perf_counter() - t0, 1)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
