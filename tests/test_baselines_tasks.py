"""The classical baselines of the stop and the move (spec §8): each ends at rest (at ``theta``) within
the usable band on the nominal plant, or its yardsticks say that it does not; the move's keep the
speed limit; the designs' own invariants (momentum, rigid travel, reference area)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.base import Controller
from agents.baselines import make_baseline, supports
from agents.baselines.direct import rigid_final, rigid_map
from agents.baselines.episodes import task_episode
from agents.baselines.lqr import LQRController, track_law, tune_lqr
from agents.baselines.ramp import Ramp, move_commands, s_curve_commands, shortest_duration, tune_ramp
from agents.baselines.shapers import ShapedSpeedController
from agents.baselines.tuning import batch_closed_loop
from crane_env import CONTROL_DT, DEFAULT_PARAMS, metrics
from crane_env.tasks import make_task
from crane_env.tasks.base import rigid_inertia

P = DEFAULT_PARAMS
W = P.omega_star
NAMES = ("direct", "ramp", "zv", "zvd", "ei", "lqr", "optimal", "tracking")
#: (task, target angle [deg]) of the runs; 180 degrees is left to bench/ (its LP plan takes ~15 s).
CASES = (("stop", None), ("move", 30.0), ("move", 90.0))
#: What is not usable within the task's horizon on the nominal plant: the direct stop and move leave
#: the load swinging (spec §8); the EI shaper's 5 % residual at its design modes, left by both of a
#: 90-degree move's transitions, decays too slowly for the 40 s horizon.
NOT_USABLE = {("stop", None): {"direct"}, ("move", 30.0): {"direct"}, ("move", 90.0): {"direct", "ei"}}


def run(controller, task: str, deg: float | None, params=P):
    """One episode through the task's env (:func:`~agents.baselines.episodes.task_episode`)."""
    return task_episode(controller, task, deg, params)


@pytest.mark.parametrize("task, deg", CASES)
def test_every_baseline_ends_at_rest_at_its_target_or_says_it_does_not(task, deg):
    """On the nominal plant through the env: in the usable band at the end (at rest; the move at
    ``theta``) or not usable by its yardsticks; the move's keep ``beta' <= 1.02 omega*``; nothing is
    faster than the LP plan, and the tracking plan is the plan where there is no error to correct.
    (One test per case, so that each case's baselines are designed and run once.)"""
    theta = 0.0 if deg is None else math.radians(deg)
    runs = {name: run(make_baseline(name, P, task=task, theta=theta), task, deg) for name in NAMES}
    fastest = runs["optimal"][1]["time_to_usable"]
    assert runs["tracking"][1]["time_to_usable"] == pytest.approx(fastest)
    for name, (r, m) in runs.items():
        tail = metrics.tail_mask(r.t)
        speed_ok = np.abs(r.beta_d[tail]) <= metrics.SPEED_TOL * W
        positions = (
            [r.d_g, r.d_p] if task == "stop" else [P.rho * (q - theta) for q in (r.beta, r.phi, r.psi)]
        )
        in_band = speed_ok & np.all([np.abs(d[tail]) <= metrics.OFFSET_TOL for d in positions], axis=0)
        if name in NOT_USABLE[task, deg]:
            assert m["time_to_usable"] is None and not in_band.all(), name
        else:
            assert m["time_to_usable"] is not None and in_band.all(), name
            assert m["time_to_usable"] >= fastest - 1e-9, name
        assert m["peak_drive_torque"] <= P.M_max * (1 + 1e-9), name
        if task == "move" and name != "direct":  # the direct move overshoots (on/off control, spec §8)
            assert m["peak_speed"] <= 1.02 * W, name


def test_every_baseline_supports_the_stop_and_the_move():
    for task in ("start", "stop", "move"):
        assert all(supports(n, task) for n in NAMES)


def test_bad_tasks_and_targets_raise():
    for name in NAMES:
        with pytest.raises(ValueError, match="task"):
            make_baseline(name, P, task="lift")

    class StartOnly(Controller):
        tasks = ("start",)

    with pytest.raises(ValueError, match="supports the tasks start, not 'move'"):
        StartOnly(P, task="move", theta=1.0)
    for name in ("ramp", "zv", "lqr"):
        with pytest.raises(ValueError, match="theta"):
            make_baseline(name, P, task="move", theta=0.0)
    with pytest.raises(ValueError, match=r"pair|scan|task"):
        tune_ramp(P, task="lift")


# --------------------------------------------------------------------------- the designs
def test_the_braking_s_curve_removes_the_momentum_and_is_tuned_within_the_scan():
    u = s_curve_commands(P, 5.0, 0.2, speed_change=-W)
    assert np.sum(u - P.M0) * CONTROL_DT == pytest.approx(-rigid_inertia(P) * W, rel=1e-12)
    assert u.min() >= -P.M_max and u.max() <= P.M0 + 1e-9
    # M0 helps braking: the shortest braking S-curve is shorter than the shortest start
    assert shortest_duration(P, 0.2, speed_change=-W) < shortest_duration(P, 0.2)
    with pytest.raises(ValueError, match="too short"):
        s_curve_commands(P, 0.9 * shortest_duration(P, 0.2, speed_change=-W), 0.2, speed_change=-W)
    c = Ramp(P, task="stop")
    T, f, ttu = tune_ramp(P, task="stop")
    assert (c.ramp_duration, c.edge) == (T, f) and ttu < 10.0


@pytest.mark.parametrize("deg", [10.0, 30.0, 90.0, 180.0])
def test_the_ramp_move_brings_a_rigid_crane_to_rest_at_theta(deg):
    theta = math.radians(deg)
    u, _start, peak = move_commands(P, W, theta, (6.0, 0.3), (5.0, 0.2))
    A, b, c = rigid_map(P)
    r = np.array([0.0, 0.0, P.M0])
    speeds = []
    for uk in u:
        r = A @ r + b * uk + c
        speeds.append(r[1])
    beta_inf, speed_inf = rigid_final(P, r)
    assert beta_inf == pytest.approx(theta, abs=1e-9) and speed_inf == pytest.approx(0.0, abs=1e-12)
    assert max(speeds) <= W * (1 + 1e-9) and peak <= W
    assert (peak < W) == (deg == 10.0)  # too short a move for a cruise at omega*: a lower peak
    assert np.all(np.abs(u) <= P.M_max)


@pytest.mark.parametrize("kind", ["zv", "ei"])
@pytest.mark.parametrize("deg", [10.0, 90.0])
def test_the_shaped_trapezoid_has_the_area_theta_and_stays_below_omega(kind, deg):
    theta = math.radians(deg)
    c = ShapedSpeedController(kind, P, task="move", theta=theta)
    assert (
        c.w_ref.max() <= W * (1 + 1e-12)
        and c.w_ref[0] == 0.0
        and c.w_ref[-1] == pytest.approx(0.0, abs=1e-12)
    )
    # the lowered peak covers the same area (shaping keeps it)
    assert np.sum(c.w_ref) * CONTROL_DT == pytest.approx(theta, rel=1e-4)
    assert c.peak <= W and c.reference(np.array([c.w_ref.size + 3]))[0][0] == 0.0
    stop = ShapedSpeedController(kind, P, task="stop")
    assert stop.w_ref[0] == pytest.approx(W) and np.all(np.diff(stop.w_ref) <= 1e-15)
    assert P.M0 - stop.J_tot * stop.a_ref.min() > -P.M_max  # braking within the torque limit


def test_batch_closed_loop_starts_from_the_tasks_state_and_scores_its_band():
    theta = math.radians(30.0)

    def hold(k, x, mem):
        return np.full(len(x), P.M0), mem

    stop = batch_closed_loop(P, hold, 1, task=make_task("stop"))  # nothing brakes: never usable
    assert np.isnan(stop["time_to_usable"][0]) and stop["final_speed_error"][0] == pytest.approx(1.0)
    move = batch_closed_loop(P, hold, 1, task=make_task("move"), theta=theta)  # at rest, short of the target
    assert np.isnan(move["time_to_usable"][0]) and move["peak_speed"][0] == pytest.approx(0.0, abs=1e-12)
    ramp = Ramp(P, task="move", theta=theta)

    def law(k, x, mem):
        return ramp.schedule(np.full(len(x), k)), mem

    m = batch_closed_loop(P, law, 1, task=make_task("move"), theta=theta)
    assert m["time_to_usable"][0] == pytest.approx(tune_ramp(P, task="move", theta=theta)[2])


def test_lqr_stop_tuning_with_a_small_budget_returns_a_usable_design():
    w = tune_lqr(P, n_random=40, n_refine=1, batch=40, seed=3, task="stop")
    _, m = run(LQRController(P, log_weights=w, task="stop"), "stop", None)
    assert m["time_to_usable"] is not None


def test_lqr_and_tracking_correct_a_heavier_payload_where_the_open_loop_plans_do_not():
    theta = math.radians(30.0)
    heavy = P.replace(m=1.2 * P.m)
    for task, deg in (("stop", None), ("move", 30.0)):
        for name in ("optimal", "tracking", "lqr"):
            _, m = run(
                make_baseline(name, P, task=task, theta=0.0 if deg is None else theta), task, deg, heavy
            )
            if name == "optimal":
                assert m["time_to_usable"] is None, (task, name)
            else:
                assert m["time_to_usable"] is not None, (task, name)


def test_the_governor_brakes_what_the_reference_would_not_and_leaves_the_reference_alone():
    c = make_baseline("tracking", P, task="move", theta=math.radians(90.0))
    ref = c.reference
    k = np.array([int(np.argmax(ref.ahead))])  # ten periods before the plan rides at omega*
    assert ref.ahead[k[0]] == pytest.approx(W, rel=1e-3)
    on = track_law(c.K, ref, k, ref.x[k], P, P.M_max, W)
    assert on[0] == pytest.approx(ref.u[k[0]], rel=1e-9)  # no deviation: the plan's own command
    behind = ref.x[k].copy()
    behind[:, :4] -= 0.05  # the whole crane 0.05 rad behind the plan, at its speed: the feedback speeds up
    free, governed = (
        track_law(c.K, ref, k, behind, P, P.M_max, None),
        track_law(c.K, ref, k, behind, P, P.M_max, W),
    )
    _, gain = ref.governor
    assert free[0] > ref.u[k[0]] and governed[0] < free[0]
    assert governed[0] == pytest.approx(ref.u[k[0]] + (W - ref.ahead[k[0]]) / gain, rel=1e-9)  # at the limit
