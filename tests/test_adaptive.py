"""The ``adaptive`` baseline (identify, re-plan, track; spec §9) and the re-plan from a state it needs."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from agents.baselines import AdaptiveTracking, lp_plan, make_baseline, supports
from agents.baselines.adaptive import IDENTIFIED, fit_plant, predicted_readings
from agents.baselines.optimal import from_state, replan
from agents.evaluation import evaluate_controller
from crane_env import DEFAULT_PARAMS as P
from crane_env.sensors import make_sensors, reading_sigmas
from crane_env.simulate import simulate_commands
from crane_env.tasks import make_task

#: An off-nominal plant inside spec §9's spread.
PLANT = P.replace(m=2600.0, m1=400.0, l=6.5, l1=8.0, rho=30.0, c=1.15 * P.c)


@pytest.mark.parametrize("task", ["start", "stop"])
def test_a_replan_from_the_tasks_own_start_is_the_plan(task):
    t = make_task(task)
    plan = lp_plan(P, task=task)
    again = replan(P, t.initial_state(P, P.omega_star), task=task)
    assert again.steps == plan.steps and np.allclose(again.commands, plan.commands, atol=1e-6 * P.M_max)


def test_a_replan_from_a_moving_state_ends_in_the_steady_motion():
    """Half a second into the nominal plan, on another plant: the new plan ends there at rest."""
    x0 = simulate_commands(PLANT, lp_plan(P).commands[:10])
    state = np.array(
        [
            getattr(x0, n)[-1]
            for n in ("alpha", "beta", "phi", "psi", "alpha_d", "beta_d", "phi_d", "psi_d", "M")
        ]
    )
    plan = replan(PLANT, state)
    end = simulate_commands(PLANT, np.r_[plan.commands, np.full(200, PLANT.M0)], x0=state)
    tail = end.t >= plan.seconds
    assert plan.terminal_error < 1e-6
    assert np.abs(end.d_p[tail]).max() < 1e-3 and np.abs(end.beta_d[tail] / PLANT.omega_star - 1).max() < 1e-4


def test_from_state_refuses_a_bad_state():
    with pytest.raises(ValueError, match="x0 must be a finite plant state of shape"):
        from_state("start", np.zeros(8))
    with pytest.raises(ValueError, match="x0 must be a finite"):
        from_state("start", np.full(9, np.nan))
    assert dataclasses.is_dataclass(from_state("stop", np.zeros(9)))


def test_predicted_readings_are_the_envs_observations_without_noise():
    """The fit's model is the env's: zero-noise sensors with the delay give the same readings."""
    sensors = {"kind": "ideal", "delay": 1}
    env = gym.make("SlewCrane-v0", sensors=sensors)
    obs, _ = env.reset(seed=0, options={"m": PLANT.m, "l": PLANT.l, "rho": PLANT.rho})
    p = env.unwrapped.params
    commands = np.r_[np.full(8, 0.9), np.full(8, -0.3)]
    seen = [obs[:6]]
    for a in commands:
        obs, *_ = env.step(np.array([a], np.float32))
        seen.append(obs[:6])
    env.close()
    y = predicted_readings(p, commands * p.M_max, p.omega_star, make_task("start"), delay=1)
    assert np.allclose(np.array(seen), y, atol=2e-6 * np.abs(y).max())


def test_the_fit_recovers_the_plant_from_clean_readings():
    task = make_task("start")
    commands = lp_plan(P).commands[:40]
    readings = predicted_readings(PLANT, commands, P.omega_star, task, delay=1)
    sigma = reading_sigmas(make_sensors("realistic"), P, P.omega_star)
    got = fit_plant(readings, commands, P, sigma, P.omega_star, task, delay=1)
    for name in IDENTIFIED:
        assert getattr(got, name) == pytest.approx(getattr(PLANT, name), rel=1e-3), name


@pytest.mark.parametrize("sensors", ["ideal", "realistic"])
def test_blind_adaptive_is_usable_near_the_plants_limit(sensors):
    """Designed for the nominal plant, on an off-nominal one: within 1.3x that plant's own limit
    (the ``robust`` design for the nominal plant is 2x slower or never usable there)."""
    limit = lp_plan(PLANT).seconds
    ctrl = make_baseline("adaptive", P, sensors=sensors)
    _, m = evaluate_controller(ctrl, PLANT, 20.0, sensors=sensors, seed=3)
    assert m["time_to_usable"] is not None and m["time_to_usable"] <= 1.3 * limit
    _, r = evaluate_controller(
        make_baseline("robust", P, sensors=sensors), PLANT, 20.0, sensors=sensors, seed=3
    )
    assert r["time_to_usable"] is None or r["time_to_usable"] > 1.5 * m["time_to_usable"]


def test_a_batch_is_driven_as_each_env_alone():
    ctrl = AdaptiveTracking(P, identify_at=(0.5, 0.75))
    env = gym.make_vec("SlewCraneRandom-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = env.reset(seed=11)
    batch, single = None, [None, None]
    for _ in range(25):
        a, batch = ctrl.predict(obs, batch)
        for i in range(2):
            ai, single[i] = ctrl.predict(obs[i], single[i])
            assert ai[0] == a[i, 0]
        obs, *_ = env.step(a)
    env.close()


def test_adaptive_supports_the_start_and_the_stop_and_refuses_bad_times():
    assert supports("adaptive", "start") and supports("adaptive", "stop") and not supports("adaptive", "move")
    for bad in [(), (0.0,), (1.0, 1.0), (2.0, 1.0), "soon", (float("nan"),)]:
        with pytest.raises(ValueError, match="identify_at"):
            AdaptiveTracking(P, identify_at=bad)
    assert make_baseline("adaptive", P).describe()["identify_at"] == [1.0, 1.5, 2.0, 2.5]
    assert make_baseline("adaptive", P, measured=True).describe()["identify_at"] == [0.5, 1.0, 1.5]
    with pytest.raises(ValueError, match="measured must be True or False"):
        make_baseline("adaptive", P, measured="yes")


def test_the_measured_box_holds_the_true_plant_of_every_informed_draw():
    from agents.baselines.adaptive import measured_box, spread_box

    env = gym.make("SlewCraneInformed-v0")
    sensors = make_sensors("realistic")
    for seed in range(40):
        env.reset(seed=seed)
        true, measured = env.unwrapped.params, env.unwrapped.measured_params
        box = measured_box(measured, sensors)
        for name in IDENTIFIED:
            lo, hi = box[name]
            assert lo <= getattr(true, name) <= hi, (seed, name)
            assert spread_box()[name][0] <= lo < hi <= spread_box()[name][1]
        assert box["c"] == spread_box()["c"]  # (not measured)
        clipped = box["l"][0] == spread_box()["l"][0] or box["l"][1] == spread_box()["l"][1]
        assert clipped or box["l"][1] / box["l"][0] == pytest.approx(1.01 / 0.99, rel=1e-9)
    env.close()


def test_the_executed_command_replaces_its_own_in_the_fit_and_the_filter():
    """A residual policy's composed command (ResidualBase.executed) is what the fit and the filter use."""
    ctrl = AdaptiveTracking(P, identify_at=(0.25, 0.5), sensors="realistic")
    env = gym.make("SlewCraneRandom-v0", sensors="realistic")
    obs, _ = env.reset(seed=4)
    state = None
    for _k in range(10):
        a, state = ctrl.predict(obs, state)
        executed = np.clip(a + 0.2, -1, 1).astype(np.float32)
        state = ctrl.with_command(state, executed)
        obs, *_ = env.step(executed)
    env.close()
    s = ctrl._slices
    commands = state[0, 1:][s["commands"]]
    assert commands[9] == pytest.approx(float(executed[0]) * P.M_max)
    assert state[0, 1:][s["last"]][0] == pytest.approx(float(executed[0]) * P.M_max)
    again = ctrl.with_command(state[:, :], np.array([0.0], np.float32))
    assert again[0, 1:][s["commands"]][9] == 0.0 and state[0, 1:][s["commands"]][9] != 0.0  # (a copy)


def test_observed_outputs_are_the_outputs_first_rows():
    from crane_env.core.layout import OBS_DIM, observed_outputs, outputs

    x = np.random.default_rng(0).normal(size=(5, 9)) * 0.1
    for task in ("start", "stop", "move"):
        t = make_task(task)
        assert np.array_equal(observed_outputs(x, PLANT, 0.2, t), outputs(x, PLANT, 0.2, t)[:, :OBS_DIM])


@pytest.mark.parametrize("guess", [0.0, 1.0, 3.0, 10.0])
def test_the_replans_guess_changes_only_where_the_bisection_starts(guess):
    x0 = make_task("start").initial_state(PLANT, PLANT.omega_star)
    assert replan(PLANT, x0, guess=guess).steps == lp_plan(PLANT).steps
    with pytest.raises(ValueError, match="guess must be a time"):
        replan(PLANT, x0, guess=-1.0)


def test_readings_earlier_than_designed_for_are_found_by_the_first_fit():
    """Built for realistic sensors (one period late), on ideal ones (at once): the first fit picks
    the delay the readings have, and the start-up stays near the limit (it never became usable
    when the fit assumed the late readings)."""
    ctrl = make_baseline("adaptive", P, sensors="realistic")
    _, m = evaluate_controller(ctrl, P, 20.0, sensors="ideal", seed=0)
    assert m["time_to_usable"] is not None and m["time_to_usable"] <= 1.05 * lp_plan(P).seconds
