"""spec §4 yardsticks (crane_env.metrics) on hand-made signals with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from crane_env import DEFAULT_PARAMS, metrics

W = 0.1  # a target speed [rad/s]
M0 = 1000.0
T = np.linspace(0.0, 40.0, 8001)  # 5 ms samples over the 40 s horizon


def signals(**over):
    """A start that is usable from t = 12 s: speed ramps to W by 10 s, offsets decay to 0 by 12 s."""
    beta_d = np.clip(T / 10.0, 0.0, 1.0) * W
    d = np.where(T < 12.0, 0.2 * (1.0 - T / 12.0), 0.0)
    base = dict(
        beta_d=beta_d,
        d_g=d,
        d_p=d,
        nu1=d / 10.0,
        nu=d / 5.0,
        Mc=np.full_like(T, M0),
        M=np.full_like(T, M0),
        alpha_d=beta_d,
    )
    base.update(over)
    return base


def compute(**over):
    return metrics.compute(T, omega_star=W, M0=M0, **signals(**over))


def test_t95_is_the_first_crossing_of_95_percent():
    m = compute()
    assert m["t95"] == pytest.approx(9.5, abs=1e-9)  # beta' = W t/10 reaches 0.95 W at 9.5 s


def test_t95_undefined_when_never_reached():
    m = compute(beta_d=np.full_like(T, 0.9 * W))
    assert math.isnan(m["t95"])


def test_time_to_usable_is_the_start_of_the_final_usable_run():
    # speed within 2 % from t = 9.8 s; offsets <= 5 cm from 0.2(1-t/12) <= 0.05 -> t >= 9 s
    m = compute()
    assert m["time_to_usable"] == pytest.approx(9.8, abs=1e-9)


def test_time_to_usable_needs_the_band_to_hold_to_the_end():
    late = signals()["d_p"].copy()
    late[T >= 35.0] = 0.06  # leaves the 5 cm band 5 s before the end
    assert math.isnan(compute(d_p=late)["time_to_usable"])


def test_time_to_usable_needs_the_last_10_s():
    d = np.where(T < 31.0, 0.2, 0.0)  # usable only for the last 9 s
    assert math.isnan(compute(d_g=d)["time_to_usable"])
    d = np.where(T < 29.0, 0.2, 0.0)  # usable for the last 11 s
    assert compute(d_g=d)["time_to_usable"] == pytest.approx(29.0)


def test_speed_band_is_two_percent_of_the_target():
    m = compute(beta_d=np.full_like(T, 1.019 * W), d_g=np.zeros_like(T), d_p=np.zeros_like(T))
    assert m["time_to_usable"] == 0.0
    m = compute(beta_d=np.full_like(T, 1.021 * W), d_g=np.zeros_like(T), d_p=np.zeros_like(T))
    assert math.isnan(m["time_to_usable"])


def test_residual_sway_is_the_max_over_the_last_10_s():
    amp = np.where(T < 30.0, 1.0, 0.03)
    s = amp * np.sin(2.0 * np.pi * T / 4.0)  # whole periods in the tail: the max is the amplitude
    m = compute(d_g=s, d_p=-2 * s, nu1=0.1 * s, nu=0.2 * s)
    assert m["residual_d_g"] == pytest.approx(0.03, rel=1e-6)
    assert m["residual_d_p"] == pytest.approx(0.06, rel=1e-6)
    assert m["residual_nu1"] == pytest.approx(0.003, rel=1e-6)
    assert m["residual_nu"] == pytest.approx(0.006, rel=1e-6)


def test_peak_elastic_torque_and_dynamic_factor():
    Mc = M0 + 2.0 * M0 * np.sin(2.0 * np.pi * T / 8.0) * np.exp(-T / 20.0)
    Mc[100] = -4.0 * M0  # the peak is of |Mc|
    m = compute(Mc=Mc)
    assert m["peak_elastic_torque"] == pytest.approx(4.0 * M0)
    assert m["dynamic_factor"] == pytest.approx(4.0)


def test_peak_and_rms_drive_torque():
    M = 3.0 * M0 * np.sin(2.0 * np.pi * T / 4.0)  # whole periods: rms = amplitude / sqrt(2)
    m = compute(M=M)
    assert m["peak_drive_torque"] == pytest.approx(3.0 * M0, rel=1e-6)
    assert m["rms_drive_torque"] == pytest.approx(3.0 * M0 / math.sqrt(2.0), rel=1e-4)
    assert compute()["rms_drive_torque"] == pytest.approx(M0)


def test_energy_counts_only_power_drawn():
    # P = M alpha' = 1000 sin(2 pi t / 4): each period draws 1000 * 4/pi J and returns as much
    M = np.full_like(T, 1000.0)
    alpha_d = np.sin(2.0 * np.pi * T / 4.0)
    assert compute(M=M, alpha_d=alpha_d)["energy"] == pytest.approx(10 * 1000.0 * 4.0 / np.pi, rel=1e-4)
    # constant power 500 W for 40 s
    assert compute(M=M, alpha_d=np.full_like(T, 0.5))["energy"] == pytest.approx(20000.0)


def test_torque_rate_integral_is_the_total_variation():
    M = M0 + 5000.0 * np.clip(1.0 - np.abs(T - 5.0), 0.0, None)  # up 5000 and back down
    assert compute(M=M)["torque_rate_integral"] == pytest.approx(10000.0)
    assert compute()["torque_rate_integral"] == 0.0


def test_batched_signals_give_one_value_per_rollout():
    one = signals()
    two = {k: np.stack([v, v * (1.5 if k in ("d_g", "d_p") else 1.0)], axis=1) for k, v in one.items()}
    m = metrics.compute(T, omega_star=W, M0=M0, **two)
    single = compute()
    for k in metrics.METRIC_UNITS:
        assert m[k].shape == (2,)
        assert m[k][0] == pytest.approx(single[k], nan_ok=True)
    assert m["residual_d_g"][1] == pytest.approx(1.5 * single["residual_d_g"], abs=1e-12)
    # 0.3 (1 - t/12) <= 0.05 from t = 10 s: later than the speed
    assert m["time_to_usable"][1] == pytest.approx(10.0, abs=1e-9)


def test_yardsticks_is_json_ready_with_none_for_undefined():
    from crane_env import simulate_commands

    p = DEFAULT_PARAMS
    r = simulate_commands(p, np.full(400, p.M0))  # holding the load: never starts
    y = metrics.yardsticks(r, p)
    assert list(y) == list(metrics.METRIC_UNITS)
    assert y["t95"] is None and y["time_to_usable"] is None
    assert y["residual_d_p"] == pytest.approx(0.0, abs=1e-9)
    assert y["dynamic_factor"] == pytest.approx(1.0)  # Mc = M0 throughout
    json.dumps(y)


def test_beats_is_lower_is_better_and_handles_undefined_yardsticks():
    ref = {k: 1.0 for k in metrics.METRIC_UNITS} | {"time_to_usable": None}
    better = {k: 0.5 for k in metrics.METRIC_UNITS}
    assert all(metrics.beats(better, ref).values())  # any time_to_usable beats "never usable"
    worse = better | {"peak_drive_torque": 1.0, "t95": None}
    lost = [k for k, ok in metrics.beats(worse, ref).items() if not ok]
    assert lost == ["t95", "peak_drive_torque"]  # a tie is not a win; never reaching 95 % loses
