"""Sensors and the plant measurement (spec §9, :mod:`crane_env.sensors`): ideal sensing is today's
observation exactly; realistic readings have the documented noise and lag, reproducibly from the
seed; the informed observation's plant entries lie within their stated errors."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import crane_env  # noqa: F401  (registers the envs)
from agents.evaluation import env_task
from crane_env import DEFAULT_PARAMS
from crane_env.core.layout import NU_RATE_SCALE, NU_SCALE
from crane_env.sensors import (
    PLANT_ENTRIES,
    REALISTIC,
    SensorConfig,
    make_sensors,
    plant_entries,
    rate_noise_gain,
)
from crane_env.vector_env import SlewCraneMoveVectorEnv, SlewCraneVectorEnv

ENV_IDS = ["SlewCrane-v0", "SlewCraneRandom-v0", "SlewCraneStop-v0", "SlewCraneMoveRandom-v0"]


def _episode(env, actions, seed):
    obs = [env.reset(seed=seed)[0]]
    for a in actions:
        o, *_ = env.step(a)
        obs.append(o)
    return np.array(obs)


def _actions(n, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (n, 1)).astype(np.float32)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_ideal_sensors_reproduce_the_observation_exactly(env_id):
    acts = _actions(60)
    plain = _episode(gym.make(env_id), acts, seed=5)
    for sensors in ("ideal", SensorConfig(), {"kind": "ideal"}):
        assert np.array_equal(_episode(gym.make(env_id, sensors=sensors), acts, seed=5), plain)
    # the informed env draws the same plants and observes them the same way, then the plant entries
    if "Random" in env_id:
        informed = _episode(gym.make(env_id.replace("Random", "Informed")), acts, seed=5)
        assert np.array_equal(informed[:, : plain.shape[1]], plain)


@pytest.mark.parametrize("delay", [1, 3])
def test_delay_lags_every_reading_by_whole_control_periods(delay):
    acts = _actions(40, 1)
    ideal = _episode(gym.make("SlewCraneMove-v0", target_angle=30), acts, seed=2)
    late = _episode(
        gym.make("SlewCraneMove-v0", target_angle=30, sensors={"kind": "ideal", "delay": delay}), acts, seed=2
    )
    assert np.array_equal(late[: delay + 1], np.repeat(ideal[:1], delay + 1, axis=0))  # the start, repeated
    assert np.array_equal(late[delay:], ideal[:-delay])


def test_realistic_noise_has_the_documented_statistics():
    """At the start-up's equilibrium (rest, holding M0) every reading is the true value plus white
    noise: mean 0, the standard deviations of spec §9 (rates: the filtered derivative's)."""
    n, p = 4000, DEFAULT_PARAMS
    env = SlewCraneVectorEnv(n, sensors={"delay": 0})
    env.reset(seed=0)
    truth = SlewCraneVectorEnv(1).reset(seed=0)[0][0].astype(np.float64)
    hold = np.full((n, 1), p.M0 / p.M_max, np.float32)
    for _ in range(30):  # (the rate filters' transient from the start: a^30 ~ 1e-7)
        obs = env.step(hold)[0].astype(np.float64)
    err = obs - truth
    atanh = np.arctanh(np.clip(obs[:, 9:11], -0.999999, 0.999999))  # the offsets' zooms before their tanh
    s_angle1, s_angle = REALISTIC.rope_noise / p.l1, REALISTIC.rope_noise / p.l
    expected = {
        # beta'/w, alpha'/w at w = omega*
        0: REALISTIC.speed_noise,
        1: REALISTIC.speed_noise,
        2: REALISTIC.torque_noise,
        3: REALISTIC.torque_noise,
        4: s_angle1 / NU_SCALE,
        5: s_angle / NU_SCALE,
        6: rate_noise_gain(REALISTIC, 0.05) * s_angle1 / NU_RATE_SCALE,
        7: rate_noise_gain(REALISTIC, 0.05) * s_angle / NU_RATE_SCALE,
    }
    for i, sigma in expected.items():
        assert abs(err[:, i].mean()) < 4 * sigma / np.sqrt(n), i
        assert err[:, i].std() == pytest.approx(sigma, rel=0.05), i
    assert atanh[:, 0].std() == pytest.approx(REALISTIC.rope_noise / 0.05, rel=0.05)  # d_g = l1 nu1
    assert atanh[:, 1].std() == pytest.approx(np.sqrt(2) * REALISTIC.rope_noise / 0.05, rel=0.05)  # + l nu
    assert np.corrcoef(err[:, 4], atanh[:, 0])[0, 1] > 0.99  # one camera reading: the angle and the offset
    assert abs(np.corrcoef(err[:, 4], err[:, 5])[0, 1]) < 0.05


def test_realistic_readings_lag_one_control_period():
    """With realistic sensors the readings track the ideal ones one step late (noise aside)."""
    acts = _actions(80, 3)
    ideal = _episode(gym.make("SlewCrane-v0"), acts, seed=0)
    real = _episode(gym.make("SlewCrane-v0", sensors="realistic"), acts, seed=0)
    lag = real[1:] - ideal[:-1]
    now = real[1:] - ideal[1:]
    for i in (0, 2, 3):  # speed, drive torque, elastic torque: noise of 0.2 % / 1 %
        assert np.abs(lag[:, i]).max() < 5 * (REALISTIC.speed_noise if i == 0 else REALISTIC.torque_noise)
        assert np.abs(lag[:, i]).mean() < np.abs(now[:, i]).mean()


def test_noise_is_reproducible_from_the_seed_and_single_equals_vector():
    acts = _actions(50, 4)
    kwargs = dict(sensors="realistic", informed=True, randomize=True)
    a = _episode(gym.make("SlewCraneMove-v0", **kwargs), acts, seed=11)
    b = _episode(gym.make("SlewCraneMove-v0", **kwargs), acts, seed=11)
    c = _episode(gym.make("SlewCraneMove-v0", **kwargs), acts, seed=12)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    vec = SlewCraneMoveVectorEnv(1, **kwargs)
    v = [vec.reset(seed=11)[0][0]]
    for act in acts:
        v.append(vec.step(act[None])[0][0])
    np.testing.assert_allclose(np.array(v), a, rtol=1e-5, atol=1e-6)


def test_informed_entries_lie_within_the_stated_errors():
    env = gym.make("SlewCraneInformed-v0")
    base = env.unwrapped
    errors = {"l": 0.01, "l1": 0.01, "rho": 0.01, "m": 0.05, "m1": 0.05}
    seen = []
    for seed in range(200):
        obs, _ = env.reset(seed=seed)
        true, meas = base.params, base.measured_params
        for key, e in errors.items():
            r = getattr(meas, key) / getattr(true, key) - 1.0
            assert abs(r) <= e, (key, r)
            seen.append((key, r))
        assert meas.c == DEFAULT_PARAMS.c  # the stiffness is not measured: the design value
        np.testing.assert_array_equal(obs[-len(PLANT_ENTRIES) :], plant_entries(meas))
        decoded = [
            (v + 1.0) * (hi - lo) / 2 + lo for v, (_, _, lo, hi) in zip(obs[-5:], PLANT_ENTRIES, strict=True)
        ]
        np.testing.assert_allclose(decoded, [getattr(meas, k) for _, k, _, _ in PLANT_ENTRIES], rtol=1e-5)
    for key, e in errors.items():  # the errors use their bounds (uniform), not a fraction of them
        rs = np.array([r for k, r in seen if k == key])
        assert rs.max() > 0.9 * e and rs.min() < -0.9 * e
    assert gym.make("SlewCraneRandom-v0").observation_space.shape == (11,)  # the blind env stays blind


def test_vector_env_autoresets_start_the_sensors_and_measure_the_new_plant():
    n = 3
    env = SlewCraneVectorEnv(n, randomize=True, sensors="realistic", informed=True, episode_seconds=1.0)
    obs, _ = env.reset(seed=0)
    first = obs[:, -5:].copy()
    for _ in range(20):
        obs, *_ = env.step(np.zeros((n, 1), np.float32))
    obs, _r, _term, _trunc, _info = env.step(np.zeros((n, 1), np.float32))  # NEXT_STEP: the reset step
    assert not np.array_equal(obs[:, -5:], first)
    for i, m in enumerate(env.measured_params):
        np.testing.assert_array_equal(obs[i, -5:], plant_entries(m))


@pytest.mark.parametrize(
    "value, match",
    [
        ("noisy", "sensors must be one of"),
        ({"rope_noise": -1}, "rope_noise"),
        ({"speed_noise": float("nan")}, "speed_noise"),
        ({"delay": 0.5}, "delay"),
        ({"rate_filter": -0.1}, "rate_filter"),
        ({"mass_error": 0.7}, "mass_error"),
        ({"camera": 1}, "unknown sensors key"),
        ({"kind": "perfect"}, "kind"),
        (3, "sensors must be"),
    ],
)
def test_bad_sensor_figures_raise_naming_them(value, match):
    with pytest.raises(ValueError, match=match):
        make_sensors(value)
    with pytest.raises(ValueError, match=match):
        gym.make("SlewCrane-v0", sensors=value)


def test_informed_must_be_a_bool():
    with pytest.raises(ValueError, match="informed"):
        gym.make("SlewCrane-v0", informed="yes")


def test_realistic_is_spec_section_9():
    assert dataclasses.asdict(REALISTIC) == {
        "rope_noise": 0.01,
        "speed_noise": 0.002,
        "torque_noise": 0.01,
        "delay": 1,
        "rate_filter": 0.1,
        "length_error": 0.01,
        "mass_error": 0.05,
    }
    assert rate_noise_gain(REALISTIC, 0.05) == pytest.approx(8.78, abs=0.01)
    assert not REALISTIC.ideal and SensorConfig().ideal


@pytest.mark.parametrize(
    "env_id", ["SlewCraneInformed-v1", "SlewCraneStopInformed-v1", "SlewCraneMoveInformed-v1"]
)
@pytest.mark.parametrize("sensors", ["ideal", "realistic"])
def test_informed_and_realistic_envs_pass_both_checkers(env_id, sensors):
    import warnings

    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id, sensors=sensors, render_mode="rgb_array").unwrapped)
        sb3_check_env(gym.make(env_id, sensors=sensors), warn=True)
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", sensors=sensors)
    obs, _ = vec.reset(seed=0)
    assert vec.observation_space.contains(obs)
    task = env_task(env_id)
    expected = {"task": task.name, **task.v1_kwargs, "randomize": True, "informed": True}
    assert gym.spec(env_id).kwargs == expected
