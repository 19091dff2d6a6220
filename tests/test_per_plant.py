"""The per-plant yardstick (spec §9, :mod:`agents.per_plant`) and the reporting over seeds
(:mod:`agents.reporting`): ratio summaries with infinitely slow plants, the IQM and its bootstrap
interval on hand-made numbers; plants drawn as the env draws them, each with its own LP limit;
the per-plant report of ``evaluate.py`` and its refusals."""

from __future__ import annotations

import csv
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import evaluate
from agents.baselines import LQRController, lp_plan
from agents.evaluation import evaluate_controller
from agents.per_plant import (
    PLANT_FIELDS,
    design_params,
    draw_plants,
    evaluate_plants,
    per_plant_env_ids,
    plant_limit,
)
from agents.reporting import bootstrap_ci, iqm, json_row, percentile, ratio_summary
from crane_env import DEFAULT_PARAMS as P

INF = math.inf
#: Reset options that pin the random env's plant to the nominal one (its draws still happen).
NOMINAL = {k: getattr(P, k) for k in PLANT_FIELDS}


# --------------------------------------------------------------------------- reporting
def test_ratio_summary_counts_a_never_usable_plant_as_infinitely_slow():
    s = ratio_summary([2.0, 1.0, None, 3.0])  # None: never usable
    assert s["usable_fraction"] == 0.75 and s["n_plants"] == 4
    assert s["ratio_median"] == 2.5  # between 2 and 3 of 1, 2, 3, inf
    assert s["ratio_p90"] == INF  # 90 % lies between 3 and inf
    assert s["ratio_iqm"] == 2.5  # the middle half: 2, 3
    s = ratio_summary([1.0, 2.0, 3.0, 4.0, 5.0])
    assert s["ratio_p90"] == pytest.approx(4.6) and s["ratio_median"] == 3.0 and s["usable_fraction"] == 1.0
    assert ratio_summary([INF, INF])["ratio_median"] == INF
    for bad in ([], [float("nan")], [-1.0]):
        with pytest.raises(ValueError):
            ratio_summary(bad)


def test_percentile_is_numpys_where_finite_and_never_nan():
    x = np.random.default_rng(0).lognormal(size=37)
    for q in (0, 10, 50, 73.3, 90, 100):
        assert percentile(x, q) == pytest.approx(np.percentile(x, q))
    with np.errstate(invalid="ignore"):
        assert math.isnan(np.percentile([1.0, INF], 50))  # what numpy does ...
    assert percentile([1.0, INF], 50) == INF  # ... and what the report says
    assert percentile([1.0, 2.0, INF], 50) == 2.0  # an infinite sample without weight does not count
    assert percentile([1.0, 2.0, INF], 0) == 1.0


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(range(1, 9)) == 4.5  # 3, 4, 5, 6
    assert iqm([1, 2, 3, 4, 5, 6, 7, INF]) == 4.5  # the infinite one is cut
    assert iqm([1, 2, 3, 4, INF, INF, INF, INF]) == INF  # one is in the middle half
    assert iqm([1.2, 1.4, 1.3]) == pytest.approx(1.3)  # three seeds: nothing to cut


def test_bootstrap_ci_brackets_the_iqm_and_tolerates_infinite_seeds():
    ci = bootstrap_ci([1.2, 1.4, 1.3, 1.5, 1.1])
    assert ci["value"] == pytest.approx(1.3) and ci["n"] == 5
    assert 1.1 <= ci["ci_low"] < 1.3 < ci["ci_high"] <= 1.5
    assert bootstrap_ci([1.2, 1.4, 1.3, 1.5, 1.1]) == ci  # seeded
    assert bootstrap_ci([2.0, 2.0, 2.0]) == {"value": 2.0, "ci_low": 2.0, "ci_high": 2.0, "n": 3}
    wide = bootstrap_ci([1.2, 1.4, INF])
    assert wide["value"] == INF and wide["ci_high"] == INF and wide["ci_low"] == pytest.approx(1.2)
    med = bootstrap_ci([1.0, 2.0, 3.0, 4.0], statistic=np.median)
    assert med["value"] == 2.5 and 1.0 <= med["ci_low"] <= med["ci_high"] <= 4.0


def test_json_rows_write_infinity_as_null_with_a_note():
    row = json_row({"ratio_median": 1.5, "ratio_p90": INF, "usable_fraction": 0.5, "n_plants": np.int64(4)})
    assert row == {
        "ratio_median": 1.5,
        "ratio_p90": None,
        "usable_fraction": 0.5,
        "n_plants": 4,
        "infinite": ["ratio_p90"],
    }
    json.dumps(row, allow_nan=False)


# --------------------------------------------------------------------------- plants
def test_plants_are_the_envs_own_draws_with_their_own_limits():
    plants = draw_plants("SlewCraneRandom-v0", 3, 7)
    env = gym.make("SlewCraneRandom-v0")
    for i, p in enumerate(plants):
        env.reset(seed=7 + i)
        assert p.seed == 7 + i and p.params == env.unwrapped.params and p.measured is None
        assert p.limit == plant_limit(p.params, p.target_speed) and p.horizon == 40.0
    assert len({p.params for p in plants}) == 3 and len({p.limit for p in plants}) > 1
    assert draw_plants("SlewCraneRandom-v0", 3, 7) == plants  # reproducible
    informed = draw_plants("SlewCraneInformed-v0", 2, 7)
    assert [p.params for p in informed] == [p.params for p in plants[:2]]  # the same plants, measured
    assert all(p.measured is not None and design_params(p) is p.measured for p in informed)
    assert design_params(plants[0]) == P  # blind: designed for nominal


@pytest.mark.parametrize("env_id", ["SlewCraneRandom-v0", "SlewCraneStopRandom-v0", "SlewCraneInformed-v0"])
def test_the_per_plant_limit_on_the_nominal_plant_is_the_nominal_limit(env_id):
    (plant,) = draw_plants(env_id, 1, 3, options=NOMINAL)
    task = "stop" if "Stop" in env_id else "start"
    assert plant.params == P
    assert plant.limit == lp_plan(P, task=task).seconds == plant_limit(P, task=task)


@pytest.mark.parametrize("task, deg", [("start", None), ("stop", None), ("move", 20.0)])
def test_the_limit_alone_is_the_plans_length(task, deg):
    from agents.baselines import lp_steps

    theta = 0.0 if deg is None else math.radians(deg)
    heavy = P.replace(m=2600.0, l=7.0)
    for p in (P, heavy):
        plan = lp_plan(p, task=task, theta=theta)
        assert lp_steps(p, task=task, theta=theta) == plan.steps
        assert plant_limit(p, task=task, theta=theta) == plan.seconds


def test_the_moves_limit_is_not_held_up_by_the_rigid_crane():
    """Under the speed limit on beta' alone the swinging load may run ahead of the crane: the
    nominal 40 degree move's shortest plan (182 periods, 9.10 s) beats the rigid crane's 9.20 s,
    where the bisection used to start as from a bound."""
    from agents.baselines import lp_steps
    from agents.baselines.optimal import NO_LIMITS, _solve
    from crane_env import CONTROL_DT, N_SUBSTEPS
    from crane_env.tasks import make_task
    from crane_env.tasks.move import rigid_move_time

    task, theta = make_task("move"), math.radians(40.0)
    K = lp_steps(P, task=task, theta=theta)
    assert K == 182 and K * CONTROL_DT < rigid_move_time(P, P.omega_star, theta)
    solve = lambda k: _solve(P, P.omega_star, k, CONTROL_DT, N_SUBSTEPS, False, NO_LIMITS, task, theta).status  # noqa: E731
    assert solve(K) == 0 and solve(K - 1) != 0


def test_every_controller_sees_the_same_plant_and_the_same_noise():
    plants = draw_plants("SlewCraneRandom-v0", 2, 11, sensors="realistic")
    again = {"again": LQRController(sensors="realistic")}  # (the lqr row is designed for the sensors too)
    res = evaluate_plants("SlewCraneRandom-v0", plants, ["lqr"], again, sensors="realistic")
    # the lqr row (designed for nominal) and the same design as a "policy" row: equal on each plant
    assert res.time_to_usable["lqr"] == res.time_to_usable["again"]
    # ideal sensors
    _, m = evaluate_controller(LQRController(), None, 40.0, env_id="SlewCraneRandom-v0", seed=11)
    assert res.time_to_usable["lqr"][0] != m["time_to_usable"]  # the noise and the delay are felt
    assert res.ratios("lqr").tolist() == [
        t / p.limit if t is not None else INF for t, p in zip(res.time_to_usable["lqr"], plants, strict=True)
    ]


def test_baselines_read_an_informed_observation():
    """On the nominal plant with ideal sensors, the informed env's observation carries the same
    state: a nominal design does exactly what it does on SlewCrane-v0."""
    _, ref = evaluate_controller(LQRController(), P, 20.0, env_id="SlewCrane-v0")
    _, got = evaluate_controller(
        LQRController(), None, 20.0, env_id="SlewCraneInformed-v0", seed=0, options=NOMINAL
    )
    # (the nominal env also reports its optimality gap; the drawn-plant env does so with limit=True)
    assert got == {k: v for k, v in ref.items() if k not in ("limit_s", "ratio")}


def test_per_plant_env_ids_are_every_tasks_random_and_informed_env():
    ids = per_plant_env_ids()
    assert {
        "SlewCraneRandom-v0",
        "SlewCraneInformed-v0",
        "SlewCraneStopRandom-v0",
        "SlewCraneMoveInformed-v0",
    } <= set(ids)
    assert "SlewCrane-v0" not in ids


# --------------------------------------------------------------------------- the command line
def test_cli_writes_the_per_plant_report(tmp_path, capsys):
    rc = evaluate.main(
        [
            "--env",
            "SlewCraneRandom-v0",
            "--episodes",
            "2",
            "--seed",
            "5",
            "--controllers",
            "lqr,optimal",
            "--no-model",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert list(data) == ["lqr", "optimal"]
    for row in data.values():
        assert {
            "ratio_median",
            "ratio_p90",
            "ratio_iqm",
            "usable_fraction",
            "n_plants",
            "env_id",
            "seed",
            "sensors",
        } <= set(row)
        assert (
            row["n_plants"] == 2
            and row["env_id"] == "SlewCraneRandom-v0"
            and row["seed"] == 5
            and row["sensors"] == "ideal"
        )
    assert data["lqr"]["usable_fraction"] == 1.0 and data["lqr"]["ratio_median"] > 1.0
    # the nominal LP plan, open loop on other plants: never usable, reported as null with a note
    assert data["optimal"]["usable_fraction"] == 0.0 and data["optimal"]["ratio_median"] is None
    assert "ratio_median" in data["optimal"]["infinite"]
    with (tmp_path / "plants.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["seed"] for r in rows] == ["5", "6"] and rows[0]["optimal_ratio"] == "inf"
    assert float(rows[0]["lqr_ratio"]) == pytest.approx(
        float(rows[0]["lqr_time_to_usable"]) / float(rows[0]["lp_limit_s"])
    )
    assert (tmp_path / "ratios.png").stat().st_size > 1000
    assert "| lqr |" in (tmp_path / "metrics.md").read_text() and "| optimal | ∞ |" in capsys.readouterr().out


def test_cli_sensors_reach_a_nominal_env(tmp_path):
    base = ["--controllers", "lqr", "--horizon", "20", "--no-model", "--no-plots"]
    assert evaluate.main([*base, "--out", str(tmp_path / "ideal")]) == 0
    assert evaluate.main([*base, "--sensors", "realistic", "--out", str(tmp_path / "real")]) == 0
    ideal, real = (json.loads((tmp_path / d / "metrics.json").read_text())["lqr"] for d in ("ideal", "real"))
    assert real["torque_rate_integral"] > ideal["torque_rate_integral"]  # the noise reaches the command


@pytest.mark.parametrize(
    "bad, msg",
    [
        (["--sweep"], "--sweep not for the per-plant report"),
        (["--param", "m=3000"], "--param not for"),
        (["--target-angle", "30"], "--target-angle is for the move"),
        (["--controllers", "pid"], "unknown pid"),
        (["--seed", "4294967295"], "seed must be an integer"),
        (
            ["--model", "agents/models/ppo_SlewCrane-v0.zip", "--env", "SlewCraneInformed-v0"],
            "the policy observes (11,)",
        ),
    ],
)
def test_cli_refuses_bad_per_plant_input(tmp_path, capsys, bad, msg):
    args = ["--env", "SlewCraneRandom-v0", "--episodes", "2", "--out", str(tmp_path)]
    assert evaluate.main(args + ([] if "--model" in bad else ["--no-model"]) + bad) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and msg in err[0] and " error: " in err[0]


def test_check_policy_counts_a_frame_stack():
    """A policy with a frame stack of k observes k of the env's observations; any other shape is refused."""
    from types import SimpleNamespace

    from gymnasium import spaces

    from agents.per_plant import check_policy

    def fake(n, k):
        return SimpleNamespace(model=SimpleNamespace(observation_space=spaces.Box(-1, 1, (n,))), n_stack=k)

    check_policy(fake(11, 1), "SlewCraneRandom-v0")
    check_policy(fake(64, 4), "SlewCraneInformed-v0")  # 4 x (11 + 5)
    for n, k, env_id in (
        (44, 1, "SlewCraneRandom-v0"),
        (11, 1, "SlewCraneInformed-v0"),
        (48, 4, "SlewCraneInformed-v0"),
    ):
        with pytest.raises(ValueError, match="observes"):
            check_policy(fake(n, k), env_id)
