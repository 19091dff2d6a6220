"""The Kalman filter in front of the full-state baselines (:mod:`agents.baselines.observer`, spec §9):
its measurement model is the observation's, its estimate converges to the true state under the
realistic sensors, it makes the LQR start-up usable and smooth with them, it lives per env of a
batch, and ideal sensors leave every baseline as it was."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import crane_env  # noqa: F401  (registers the envs)
from agents.baselines import make_baseline
from agents.baselines.linear import tolerance_scale
from agents.baselines.observer import KalmanObserver, ProcessNoise, measurement_noise
from agents.evaluation import evaluate_controller
from crane_env import DEFAULT_PARAMS
from crane_env import dynamics as dyn
from crane_env.core.layout import outputs
from crane_env.core.observation import observation
from crane_env.sensors import REALISTIC, make_sensors, rate_noise_gain
from crane_env.tasks import make_task

P = DEFAULT_PARAMS
W = P.omega_star


def _episode(controller, env_id="SlewCrane-v0", seed=0, steps=200, **env_kwargs):
    """Observations, actions, the true task-frame states and the controller's estimates of one episode."""
    env = gym.make(env_id, **env_kwargs)
    obs, _ = env.reset(seed=seed)
    ob = controller.observer
    state, start = None, np.ones(1, bool)
    O, A, X, E = [], [], [], []
    for _ in range(steps):
        o = obs[None].astype(np.float64)
        if ob is not None:  # the estimate predict acts on (the filter's part of the recurrent state)
            mem = np.zeros((1, 1 + controller.n_memory + ob.n_memory)) if state is None else state
            x, _ = ob.estimate(mem[:, 0].astype(np.int64), o, mem[:, -ob.n_memory :], controller.state_of(o))
            E.append(x[0])
        X.append(env.unwrapped.frame_state)
        action, state = controller.predict(obs, state, start)
        start = np.zeros(1, bool)
        O.append(obs)
        A.append(action)
        obs, *_ = env.step(action)
    return np.array(O), np.array(A), np.array(X), np.array(E)


def test_measurement_model_is_the_observation_of_the_state():
    """``C s + y0`` is the observation's entries of the state (start-up and the move's remaining arc)."""
    rng = np.random.default_rng(0)
    for task in ("start", "move"):
        t = make_task(task)
        ob = KalmanObserver(P, W, 0.05, t, REALISTIC)
        x = dyn.initial_state(P) + rng.normal(0, 1e-3, (5, 9)) * np.r_[[1.0] * 8, 1e6]
        y = observation(outputs(x, P, W, t), t).astype(np.float64)
        np.testing.assert_allclose(
            ob.coordinates(x) @ ob.C.T + ob.y0, y[:, ob.obs_index], rtol=1e-6, atol=1e-6
        )
        np.testing.assert_allclose(
            ob.plant_state(ob.coordinates(x))[:, 0 if ob.position else 4 :],
            (x if ob.position else x[:, 4:]),
            rtol=1e-12,
            atol=1e-12,
        )
    # the readings' noise, in observation units: spec §9's figures
    np.testing.assert_allclose(
        measurement_noise(REALISTIC, P, W),
        [0.002 * P.omega_star / W] * 2 + [0.01] * 2 + [0.01 / P.l1 / 0.1, 0.01 / P.l / 0.1],
        rtol=1e-3,
    )


def test_estimate_converges_to_the_true_state_under_realistic_sensors():
    """From 5 s into the LQR start-up on the estimate's errors are well below what the sensors read:
    the rope angles' under 30 % of the readings' noise, the rope rates' under 10 % of the filtered
    derivative's, the crane's speed under 30 % of the encoder's (measured: 0.20, 0.13; 0.02, 0.03; 0.17)."""
    c = make_baseline("lqr", sensors="realistic")
    _, _, X, E = _episode(c, sensors="realistic", steps=200)
    late = slice(100, None)
    nu1, nu = (np.array(v) for v in dyn.rope_deviations(X[:, :4], P))
    e_nu1, e_nu = (np.array(v) for v in dyn.rope_deviations(E[:, :4], P))
    r_nu1, r_nu = (np.array(v) for v in dyn.rope_deviations(X[:, 4:8], P))
    er_nu1, er_nu = (np.array(v) for v in dyn.rope_deviations(E[:, 4:8], P))
    rms = lambda a, b: float(np.sqrt(np.mean((a[late] - b[late]) ** 2)))  # noqa: E731
    s1, s = REALISTIC.rope_noise / P.l1, REALISTIC.rope_noise / P.l
    gain = rate_noise_gain(REALISTIC, 0.05)  # the filtered rates' noise per unit angle noise
    assert rms(e_nu1, nu1) < 0.3 * s1 and rms(e_nu, nu) < 0.3 * s
    assert rms(er_nu1, r_nu1) < 0.1 * gain * s1 and rms(er_nu, r_nu) < 0.1 * gain * s
    assert rms(E[:, 5], X[:, 5]) < 0.3 * REALISTIC.speed_noise * P.omega_star
    # and it starts from the (noisy) reading of the start: errors of the sensors' order
    assert abs(e_nu[0] - nu[0]) < 5 * s and abs(E[0, 5] - X[0, 5]) < 5 * REALISTIC.speed_noise * P.omega_star


def test_ideal_sensors_leave_the_baselines_unchanged():
    """No observer with ideal sensors: the same actions as without the argument, for every baseline."""
    rng = np.random.default_rng(1)
    x = dyn.initial_state(P) + rng.normal(0, 1e-3, (4, 9)) * np.r_[[1.0] * 8, 1e6]
    obs = observation(outputs(x, P, W))
    for name in ("lqr", "tracking", "zv", "ramp", "optimal", "direct"):
        plain = make_baseline(name)
        for sensors in ("ideal", {"kind": "ideal"}):
            c = make_baseline(name, sensors=sensors)
            assert c.observer is None
            s0 = s1 = None
            for _ in range(3):
                (a0, s0), (a1, s1) = plain.predict(obs, s0), c.predict(obs, s1)
                assert np.array_equal(a0, a1) and np.array_equal(s0, s1), name
    # the open-loop and input-shaped baselines take the sensors and read the observation as before
    for name in ("zv", "ramp", "optimal"):
        assert make_baseline(name, sensors="realistic").observer is None
    assert make_baseline("lqr", sensors="realistic").observer is not None
    assert make_baseline("tracking", sensors="realistic", observer=False).observer is None


def test_lqr_start_with_realistic_sensors_and_the_observer_is_usable_and_smooth():
    """On the nominal plant: usable within 0.2 s of the ideal sensors' time, with a torque-rate
    integral within 3x of theirs (the raw noisy state: > 20x)."""
    _, ideal = evaluate_controller(make_baseline("lqr"), P, 40.0, seed=0)
    _, lqg = evaluate_controller(
        make_baseline("lqr", sensors="realistic"), P, 40.0, seed=0, sensors="realistic"
    )
    _, raw = evaluate_controller(
        make_baseline("lqr", sensors="realistic", observer=False), P, 40.0, seed=0, sensors="realistic"
    )
    assert lqg["time_to_usable"] is not None and abs(lqg["time_to_usable"] - ideal["time_to_usable"]) < 0.2
    assert lqg["torque_rate_integral"] < 3.0 * ideal["torque_rate_integral"]
    assert raw["torque_rate_integral"] > 20.0 * ideal["torque_rate_integral"]


def test_stop_and_a_longer_delay_are_estimated_too():
    """The stop with realistic sensors, and the start-up with three periods of delay, are usable
    with the observer (the filter predicts the delayed estimate forward with its last commands)."""
    _, stop = evaluate_controller(
        make_baseline("lqr", task="stop", sensors="realistic"),
        P,
        40.0,
        env_id="SlewCraneStop-v0",
        seed=0,
        sensors="realistic",
    )
    assert stop["time_to_usable"] is not None and stop["time_to_usable"] < 4.5
    late = {"delay": 3}
    c = make_baseline("lqr", sensors=late)
    assert c.observer.n_memory == 8 + 3
    _, m = evaluate_controller(c, P, 40.0, seed=0, sensors=late)
    assert m["time_to_usable"] is not None and m["time_to_usable"] < 6.0


def test_batched_filters_equal_single_ones_and_restart_per_env():
    """Three episodes' observations in one batch give each episode's own actions; an env restarted
    by ``episode_start`` starts its filter afresh."""
    c = make_baseline("tracking", sensors="realistic")
    runs = [_episode(c, "SlewCraneRandom-v0", seed=s, steps=40, sensors="realistic")[:2] for s in (3, 4, 5)]
    state = None
    for k in range(40):
        obs = np.stack([o[k] for o, _ in runs])
        a, state = c.predict(obs, state, np.full(3, k == 0))
        np.testing.assert_allclose(a, np.stack([acts[k] for _, acts in runs]), atol=1e-6)
    # env 1 restarts with episode 0's observations: its actions are episode 0's from the start
    for k in range(10):
        obs = np.stack([runs[0][0][39], runs[0][0][k], runs[2][0][39]])
        a, state = c.predict(obs, state, np.array([False, k == 0, False]))
        np.testing.assert_allclose(a[1], runs[0][1][k], atol=1e-6)


def test_bad_observer_arguments_raise():
    with pytest.raises(ValueError, match="process_noise needs the observer"):
        make_baseline("lqr", process_noise={"rate": 0.1})
    with pytest.raises(ValueError, match="observer must be"):
        make_baseline("lqr", sensors="realistic", observer="yes")
    with pytest.raises(ValueError, match=r"process_noise\.rate"):
        ProcessNoise(rate=-1.0)
    with pytest.raises(ValueError, match="unknown process_noise"):
        make_baseline("lqr", sensors="realistic", process_noise={"state": 0.1})
    with pytest.raises(ValueError, match="sensors"):
        make_baseline("ramp", sensors="noisy")
    # more rate noise: a filter that trusts the readings more (a larger gain on the rope angles)
    soft = KalmanObserver(P, W, 0.05, make_task("start"), make_sensors("realistic"), {"rate": 0.01})
    hard = KalmanObserver(P, W, 0.05, make_task("start"), make_sensors("realistic"), {"rate": 0.3})
    scale = tolerance_scale(P, W)
    assert np.abs(hard.L / scale[:, None]).sum() > np.abs(soft.L / scale[:, None]).sum()
