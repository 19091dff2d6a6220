"""The classical baselines: the predict protocol, shaper and LP design, and their start-ups (spec §3-4)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.base import Controller, ScheduleController
from agents.baselines import BASELINES, make_baseline, make_baselines
from agents.baselines.linear import (
    full_state,
    relative_model,
    relative_state,
    steady_motion,
    total_inertia,
)
from agents.baselines.lqr import LQRController, lqr_gain
from agents.baselines.optimal import OptimalPlan, PlanLimits, _solve, lp_limit, lp_plan
from agents.baselines.ramp import RampStart, s_curve_commands, shortest_duration
from agents.baselines.shapers import (
    ShapedSpeedController,
    convolve,
    ei_shaper,
    pendulum_modes,
    residual_vibration,
    zv_shaper,
    zvd_shaper,
)
from agents.evaluation import evaluate_controller
from crane_env import DEFAULT_PARAMS, metrics, simulate_commands, torque_drive_plant
from crane_env import dynamics as dyn
from crane_env.core.layout import outputs
from crane_env.core.observation import observation
from crane_env.env import state_from_observation

P = DEFAULT_PARAMS
W = P.omega_star


@pytest.fixture(scope="module")
def nominal_runs():
    """Every baseline, designed for and run on the nominal plant through the one rollout loop."""
    return {name: evaluate_controller(c, P) for name, c in make_baselines(P).items()}


# --------------------------------------------------------------------------- start-ups
def test_every_baseline_reaches_the_target_speed(nominal_runs):
    for name, (r, m) in nominal_runs.items():
        tail = r.t >= r.t[-1] - 10.0
        mean_speed = np.trapezoid(r.beta_d[tail], r.t[tail]) / 10.0
        assert abs(mean_speed / W - 1.0) < 0.02, name
        assert m["t95"] is not None and m["t95"] < 10.0, name


def test_every_torque_controlled_baseline_is_usable_on_the_design_plant(nominal_runs):
    for name, (_, m) in nominal_runs.items():
        if name != "direct":
            assert m["time_to_usable"] is not None, name
            assert m["peak_drive_torque"] <= P.M_max * (1 + 1e-9), name


def test_direct_start_sways_at_least_ten_times_more_than_the_optimal_plan(nominal_runs):
    d, o = nominal_runs["direct"][1], nominal_runs["optimal"][1]
    assert d["time_to_usable"] is None  # undamped: the paper's direct start never settles
    for key in ("residual_d_g", "residual_d_p", "residual_nu1", "residual_nu"):
        assert d[key] >= 10.0 * o[key], key
    assert d["residual_d_p"] > 0.3  # tens of cm of payload swing remain


def test_nothing_is_faster_than_the_lp_limit(nominal_runs):
    limit, _ = lp_limit(P)
    for name, (_, m) in nominal_runs.items():
        if m["time_to_usable"] is not None:
            assert m["time_to_usable"] >= nominal_runs["optimal"][1]["time_to_usable"] - 1e-9, name
    assert nominal_runs["optimal"][1]["time_to_usable"] <= limit


# --------------------------------------------------------------------------- optimal (LP)
def test_optimal_plan_ends_with_zero_residual_on_the_linear_model():
    plan = lp_plan(P)
    assert np.all(np.abs(plan.commands) <= P.M_max * (1 + 1e-12))
    assert plan.terminal_error < 1e-6  # tolerance units
    hold = np.full(400 - plan.steps, P.M0)
    r = simulate_commands(P, np.r_[plan.commands, hold])
    after = r.t >= plan.seconds
    assert np.max(np.abs(r.d_g[after])) < 1e-6 and np.max(np.abs(r.d_p[after])) < 1e-6
    assert np.max(np.abs(r.beta_d[after] / W - 1.0)) < 1e-6
    assert np.max(np.abs(r.Mc[after] - P.M0)) < 1e-3  # the transmission is still too
    assert np.max(np.abs(r.M[after] - P.M0)) < 1e-3


def test_optimal_horizon_is_the_shortest_feasible_one():
    plan = lp_plan(P)
    assert _solve(P, W, plan.steps - 1, 0.05, 10, smooth=False).status != 0
    # the rigid body alone needs J_tot omega* / (M_max - M0) = 2.12 s; the sway costs more
    assert plan.seconds > total_inertia(P) * W / (P.M_max - P.M0)
    assert plan.seconds == pytest.approx(3.95)


def test_lp_limit_is_cached_per_parameter_set():
    assert lp_plan(P) is lp_plan(P)
    heavy = P.replace(m=3000.0)
    assert lp_limit(heavy)[0] > lp_limit(P)[0]  # more inertia, same torque


def test_limited_plan_keeps_its_limits_and_is_no_shorter():
    """The LP limit under a command, swing and elastic-torque limit (PlanLimits): every limit
    holds at the control steps (the substeps between may exceed a state limit by a little),
    the plan still ends at rest relative to the steady motion, and it takes longer."""
    limits = PlanLimits(command=0.96, offset=1.2, elastic=2.0e5)
    plan = lp_plan(P, limits=limits)
    free = lp_plan(P)
    assert plan.steps > free.steps and plan.terminal_error < 1e-6
    assert np.abs(plan.commands).max() <= 0.96 * P.M_max * (1 + 1e-12)
    r = simulate_commands(P, np.r_[plan.commands, np.full(400 - plan.steps, P.M0)])
    steps = np.isclose(np.mod(r.t + 1e-9, 0.05), 0.0, atol=1e-6)
    assert np.abs(r.d_p[steps]).max() <= 1.2 * (1 + 1e-6)
    assert np.abs(r.Mc[steps]).max() <= 2.0e5 * (1 + 1e-6)
    assert np.abs(r.d_p).max() <= 1.2 * 1.01 and np.abs(r.Mc).max() <= 2.0e5 * 1.01
    after = r.t >= plan.seconds
    assert np.max(np.abs(r.d_p[after])) < 1e-6 and np.max(np.abs(r.beta_d[after] / W - 1.0)) < 1e-6
    # a limit that binds nowhere changes nothing; the limits reach the baseline and its description
    assert lp_plan(P, limits=PlanLimits(offset=100.0)).steps == free.steps
    ctrl = OptimalPlan(P, limits={"offset": 1.2})
    assert ctrl.limits == PlanLimits(offset=1.2) and ctrl.describe()["limits"]["offset"] == 1.2


def test_one_signed_plans_keep_their_command_range_and_take_longer():
    """PlanLimits.command_range: a start-up that never brakes and a stop that never drives forward
    past 0.17 M_max keep their bounds, still end at rest (zero residual), and are longer than the LP
    limit by bench/bench_one_signed.py's figures (4.20 s and 4.25 s against 3.95 s and 3.70 s)."""
    for task, bounds, seconds in (("start", (0.0, 1.0), 4.20), ("stop", (-1.0, 0.17), 4.25)):
        plan = lp_plan(P, task=task, limits=PlanLimits(command_range=bounds))
        u = plan.commands / P.M_max
        assert u.min() >= bounds[0] - 1e-12 and u.max() <= bounds[1] + 1e-12
        assert plan.terminal_error < 1e-6 and plan.seconds == pytest.approx(seconds)
        assert plan.seconds > lp_plan(P, task=task).seconds
    # within the symmetric bound; the bounds checked
    assert PlanLimits(command=0.5, command_range=[-1, 0.8]).command_bounds() == (-0.5, 0.5)
    for bad in ((0.5, 0.5), (-2.0, 1.0), (0.0,), "01", (True, 1.0)):
        with pytest.raises(ValueError, match="command_range"):
            PlanLimits(command_range=bad)
    with pytest.raises(ValueError, match="leaves no command"):
        PlanLimits(command=0.5, command_range=(0.6, 1.0))


def test_keeping_95_percent_speed_from_the_direct_starts_t95_costs_the_most_time():
    """spec §4 vs the issue's bar: a start that reaches 95 % speed as soon as the direct start
    (2.46 s) and stays there needs 7.6 s to end at rest: 1.9x the LP limit, beyond the 1.5x
    asked for ``time_to_usable``. (Touching 95 % and braking again is what beats ``t95`` sooner.)"""
    plan = lp_plan(P, limits=PlanLimits(reach=2.45))
    assert plan.seconds == pytest.approx(7.6) and plan.seconds > 1.5 * lp_plan(P).seconds
    r = simulate_commands(P, np.r_[plan.commands, np.full(400 - plan.steps, P.M0)])
    steps = np.isclose(np.mod(r.t + 1e-9, 0.05), 0.0, atol=1e-6) & (r.t >= 2.45 - 1e-9)
    assert r.beta_d[steps].min() >= 0.95 * W * (1 - 1e-9)


def test_touching_95_percent_first_is_fast_only_if_the_speed_may_fall_far_again():
    """``touch``: 95 % speed at the direct start's t95 (2.45 s), then free: the plan is within
    1.5x the LP limit, but only because the boom falls back below half speed; with a floor of
    0.5 omega* after the touch it takes more than 1.5x (bench/bench_t95.py has the whole table)."""
    free = lp_plan(P)
    touch = lp_plan(P, limits=PlanLimits(touch=2.45))
    held = lp_plan(P, limits=PlanLimits(touch=2.45, floor=0.5))
    assert touch.seconds <= 1.5 * free.seconds < held.seconds
    for plan, floor in ((touch, None), (held, 0.5)):
        r = simulate_commands(P, np.r_[plan.commands, np.full(400 - plan.steps, P.M0)])
        assert metrics.t95(r.t, r.beta_d, W) <= 2.45 + 1e-9
        steps = (
            np.isclose(np.mod(r.t + 1e-9, 0.05), 0.0, atol=1e-6)
            & (r.t >= 2.45 - 1e-9)
            & (r.t <= plan.seconds)
        )
        lowest = r.beta_d[steps].min() / W
        assert lowest < 0.5 if floor is None else lowest >= floor * (1 - 1e-9)


def test_stiffness_robust_plan_ends_near_rest_on_every_stiffness_of_the_spread():
    """PlanLimits.stiffness (spec §9: c is not measured): the plan still ends at rest on its design
    plant and, simulated on c (1 +- 0.1, 0.2), ends within the band's tolerances there (offsets
    <= 5 cm, speed within 2 %), where the plain LP plan does not; it is a little longer."""
    robust = lp_plan(P, limits=PlanLimits(stiffness=0.2, stiffness_band=1.0))
    plain = lp_plan(P)
    assert robust.terminal_error < 1e-6 and plain.steps < robust.steps <= 1.15 * plain.steps

    def end_error(plan, c_factor):  # the worst band ratio at the plan's end, on the plant c * factor
        q = P.replace(c=P.c * c_factor)
        r = simulate_commands(q, np.r_[plan.commands, np.full(400 - plan.steps, P.M0)])
        k = np.searchsorted(r.t, plan.seconds - 1e-9)
        return max(
            abs(r.d_g[k]) / metrics.OFFSET_TOL,
            abs(r.d_p[k]) / metrics.OFFSET_TOL,
            abs(r.beta_d[k] / W - 1.0) / metrics.SPEED_TOL,
        )

    for f in (0.8, 0.9, 1.1, 1.2):
        assert end_error(robust, f) <= 1.0 + 1e-6, f
    assert max(end_error(plain, f) for f in (0.8, 1.2)) > 1.0
    ctrl = make_baseline("robust", P)
    assert (
        ctrl.limits.stiffness == 0.2 and ctrl.limits.stiffness_band == 1.0 and ctrl.plan.steps == robust.steps
    )
    assert make_baseline("robust", P, limits={"stiffness_band": 0.5}).limits.stiffness_band == 0.5


@pytest.mark.parametrize(
    "limits, match",
    [
        ({"stiffness": 1.0}, "stiffness"),
        ({"stiffness_band": 0.0}, "stiffness_band"),
        ({"command": 1.5}, "command"),
        ({"command": 0.0}, "command"),
        ({"offset": -1.0}, "offset"),
        ({"elastic": float("nan")}, "elastic"),
        ({"swing": 1.0}, "unknown"),
        ("tight", "limits"),
        ({"floor": 0.5}, "floor"),
        ({"touch": 2.0, "floor": 1.5}, "floor"),
        ({"free_ends": 0.0}, "free_ends"),
        ({"free_ends": True}, "free_ends"),
    ],
)
def test_bad_plan_limits_raise(limits, match):
    with pytest.raises(ValueError, match=match):
        OptimalPlan(P, limits=limits)


# --------------------------------------------------------------------------- shapers
@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.25])
def test_zv_and_zvd_cancel_their_mode(zeta):
    for shaper in (zv_shaper(1.3, zeta), zvd_shaper(1.3, zeta)):
        A, t = shaper
        assert A.sum() == pytest.approx(1.0) and np.all(A > 0) and t[0] == 0.0
        assert residual_vibration(shaper, 1.3, zeta) == pytest.approx(0.0, abs=1e-12)
    # ZVD: zero slope too, so it is less sensitive to a frequency error than ZV
    v_zv = residual_vibration(zv_shaper(1.3, zeta), 1.3 * 1.15, zeta)
    v_zvd = residual_vibration(zvd_shaper(1.3, zeta), 1.3 * 1.15, zeta)
    assert v_zvd < 0.5 * v_zv


def test_ei_undamped_is_the_classical_shaper():
    A, t = ei_shaper(2.0, 0.0, 0.05)
    np.testing.assert_allclose(A, [0.2625, 0.475, 0.2625])
    np.testing.assert_allclose(t, [0.0, np.pi / 2.0, np.pi])


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.2])
def test_ei_has_its_hump_at_the_design_frequency(zeta):
    s = ei_shaper(1.0, zeta, 0.05)
    assert s[0].sum() == pytest.approx(1.0)
    assert residual_vibration(s, 1.0, zeta) == pytest.approx(0.05, abs=1e-9)
    w = np.linspace(0.7, 1.3, 601)
    v = residual_vibration(s, w, zeta)
    inside = (w > 0.86) & (w < 1.14)
    assert v[inside].max() <= 1.01 * 0.05  # vibration within the tolerance over a wide band
    assert v[w == w[np.argmin(np.abs(w - 1.0))]][0] == pytest.approx(v[inside].max(), abs=2e-3)


def test_convolved_shapers_cancel_both_modes():
    s = convolve(zv_shaper(1.08), zvd_shaper(3.76))
    assert len(s[0]) == 6 and s[0].sum() == pytest.approx(1.0) and np.all(np.diff(s[1]) >= 0)
    assert residual_vibration(s, 1.08) == pytest.approx(0.0, abs=1e-12)
    assert residual_vibration(s, 3.76) == pytest.approx(0.0, abs=1e-12)


def test_shaper_modes_come_from_the_eigen_analysis():
    # with a vanishing speed loop the closed-loop pendulum modes are the torque-held ones (spec §2)
    modes = pendulum_modes(P, kp=1e-3, ki=0.0, dt=0.05)
    np.testing.assert_allclose([w for w, _ in modes], P.natural_frequencies[1:3], rtol=1e-4)
    assert [round(w, 3) for w in P.natural_frequencies[1:3]] == [1.08, 3.761]
    # the default loop shifts and damps them; a heavier payload lowers the slow mode
    c = ShapedSpeedController("zv")
    assert c.modes[0][1] > 0.05 and c.modes[0] != modes[0]
    heavy = ShapedSpeedController("zv", P.replace(l=8.0))
    assert heavy.modes[0][0] < c.modes[0][0]


def test_shaped_reference_rises_to_the_target_within_the_torque_limit():
    c = ShapedSpeedController("zvd")
    assert np.all(np.diff(c.w_ref) >= -1e-15) and c.w_ref[0] == 0.0
    w, a = c.reference(np.array([c.w_ref.size + 5]))
    assert w[0] == W and a[0] == 0.0
    assert np.max(c.a_ref) * total_inertia(P) + P.M0 < P.M_max
    assert c.reference_duration == pytest.approx(c.shaper[1][-1] + W / c.accel, abs=0.1)


# --------------------------------------------------------------------------- LQR, ramp
def test_lqr_closed_loop_is_stable_and_integrates_the_speed_error():
    m = relative_model(P)
    K = lqr_gain(P)
    A = np.zeros((9, 9))
    A[:8, :8] = m.F
    A[8, 4], A[8, 8] = 0.05, 1.0
    Acl = A - np.outer(np.r_[m.g, 0.0], K)
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1.0
    assert K[8] != 0.0  # integral action


def test_lqr_antiwindup_freezes_the_integral_while_saturated():
    c = LQRController()
    x0 = dyn.initial_state(P)[None]
    u, mem = c.torque(np.zeros(1, int), x0, np.zeros((1, 1)))
    assert u[0] == P.M_max  # 50 tolerances short of the target: saturated
    assert mem[0, 0] == 0.0  # ... and the integrator does not wind up
    at_target = full_state(steady_motion(P, W * 1.01))[None]
    u, mem = c.torque(np.zeros(1, int), at_target, np.zeros((1, 1)))
    assert mem[0, 0] == pytest.approx(0.05 * 0.01 * W)  # near the target it integrates
    assert u[0] < P.M0  # and brakes an overspeed


def test_lqr_rejects_an_unknown_resisting_torque():
    plant = P.replace(M0=0.8 * P.M0)  # designed for 25.75 kN m, meets 20.6 kN m
    r, m = evaluate_controller(LQRController(target_speed=plant.omega_star), plant)
    assert m["time_to_usable"] is not None
    assert abs(r.beta_d[-1] / plant.omega_star - 1.0) < 0.005


def test_ramp_commands_carry_the_momentum_of_the_target_motion():
    for T, f in ((3.0, 0.1), (8.0, 0.3), (12.0, 0.5)):
        u = s_curve_commands(P, T, f)
        assert np.sum(u - P.M0) * 0.05 == pytest.approx(total_inertia(P) * W, rel=1e-12)
        assert np.all(u >= P.M0 - 1e-9) and u.max() <= P.M_max
    with pytest.raises(ValueError, match="too short"):
        s_curve_commands(P, 0.9 * shortest_duration(P, 0.2), 0.2)
    with pytest.raises(ValueError, match="edge"):
        s_curve_commands(P, 5.0, 0.7)


def test_ramp_is_tuned_within_the_scan():
    c = RampStart()
    assert shortest_duration(P, c.edge) <= c.ramp_duration <= 15.0
    assert c.duration == pytest.approx(np.ceil(c.ramp_duration / 0.05) * 0.05)


# --------------------------------------------------------------------------- the protocol
def _obs(x):
    return observation(outputs(x, P, W))


def test_predict_follows_sb3_conventions():
    c = LQRController()
    x0 = dyn.initial_state(P)
    a, s = c.predict(_obs(x0))
    assert a.shape == (1,) and a.dtype == np.float32 and s.shape == (1, 2)
    assert a[0] == pytest.approx(1.0)  # M_max
    batch = np.stack([_obs(x0), _obs(full_state(steady_motion(P, W)))])
    a, s = c.predict(batch, state=None, episode_start=np.array([True, True]), deterministic=True)
    assert a.shape == (2, 1) and np.all(np.abs(a) <= 1.0)
    assert a[1, 0] == pytest.approx(P.M0 / P.M_max, abs=1e-5)  # at the target it holds the load
    np.testing.assert_array_equal(s[:, 0], [1.0, 1.0])  # step counters


def test_episode_start_resets_the_memory_of_that_env_only():
    c = ScheduleController(np.array([1e5, 2e5, 3e5]), P)
    obs = np.stack([_obs(dyn.initial_state(P))] * 2)
    _, s = c.predict(obs)
    a, s = c.predict(obs, s, np.array([False, True]))
    np.testing.assert_allclose(a[:, 0] * P.M_max, [1.9e5, 1e5], rtol=1e-6)  # 2e5 is clipped to M_max
    for _ in range(3):
        a, s = c.predict(obs, s, np.array([False, False]))
    np.testing.assert_allclose(a[:, 0] * P.M_max, [P.M0, P.M0], rtol=1e-6)  # after the schedule: M0
    with pytest.raises(ValueError, match="state"):
        c.predict(obs, np.zeros((3, 1)))


def test_controllers_see_the_plant_state_through_the_observation():
    rng = np.random.default_rng(0)
    z = steady_motion(P, W) + rng.normal(0, 1, 8) * relative_model(P).scale
    z[-1] = 0.6 * P.M_max  # the observation clips M to M_max
    x = full_state(z)
    back = state_from_observation(_obs(x), P, W)
    np.testing.assert_allclose(relative_state(back), relative_state(x), rtol=1e-5, atol=1e-9)


def test_relative_model_is_the_plant_in_relative_coordinates():
    m = relative_model(P)
    rng = np.random.default_rng(1)
    x = dyn.initial_state(P) + rng.normal(0, 1e-3, 9)
    x[8] = 5e4
    plant = torque_drive_plant(P)
    np.testing.assert_allclose(
        relative_state(plant.step(x, 1e5)), m.F @ relative_state(x) + m.g * 1e5 + m.h, rtol=1e-10, atol=1e-12
    )
    np.testing.assert_allclose(m.F @ m.target + m.g * P.M0 + m.h, m.target, atol=1e-12)  # steady motion


def test_bad_designs_raise_value_errors():
    with pytest.raises(ValueError, match="unknown controller"):
        make_baseline("pid")
    with pytest.raises(ValueError, match="kind"):
        ShapedSpeedController("zz")
    with pytest.raises(ValueError, match="bandwidth"):
        ShapedSpeedController("zv", bandwidth=-1.0)
    with pytest.raises(ValueError, match="log_weights"):
        LQRController(log_weights=(1.0, 2.0))
    with pytest.raises(ValueError, match="target_speed"):
        LQRController(target_speed=0.0)
    with pytest.raises(ValueError, match="params"):
        Controller(params={"m": 1.0})
    assert set(BASELINES) == {"direct", "ramp", "zv", "zvd", "ei", "lqr", "optimal", "replan"}


def test_the_controller_table_gives_every_list_of_baselines():
    from agents.baselines import (
        CONTROLLER_SPECS,
        CONTROLLER_TABLE,
        EXTRA_BASELINES,
        PER_PLANT_BASELINES,
        teachers,
    )
    from agents.baselines.direct import DirectMove, DirectStart, DirectStop
    from agents.cli.evaluate import CONTROLLERS

    names = [s.name for s in CONTROLLER_TABLE]
    assert list(BASELINES) + list(EXTRA_BASELINES) == names
    assert CONTROLLERS == tuple(BASELINES)
    assert CONTROLLERS == ("direct", "ramp", "zv", "zvd", "ei", "lqr", "optimal", "replan")
    assert PER_PLANT_BASELINES == tuple(names)
    assert teachers() == tuple(n for n in names if n != "direct")
    assert teachers(feedback=True) == ("zv", "zvd", "ei", "lqr", "replan", "tracking", "robust", "adaptive")
    for spec in CONTROLLER_TABLE:  # the table's tasks are those the controller's classes take
        classes = (DirectStart, DirectStop, DirectMove) if spec.name == "direct" else (spec.controller_class,)
        classes += () if spec.manual_class is None else (spec.manual_class,)  # (manual mode's, spec §10)
        declared = {t for cls in classes for t in (cls.tasks or ("start", "stop", "move"))}
        assert set(spec.tasks) == declared, spec.name
    manual = [n for n in names if "manual" in CONTROLLER_SPECS[n].tasks]
    assert manual == ["direct", "zv", "zvd", "lqr", "replan"]  # spec §10's baselines


def test_lqr_tuning_search_returns_a_usable_design():
    from agents.baselines.lqr import WEIGHT_NAMES, tune_lqr

    w = tune_lqr(P, n_random=40, n_refine=1, batch=40, seed=3)
    assert len(w) == len(WEIGHT_NAMES) and all(np.isfinite(w))
    _, m = evaluate_controller(LQRController(log_weights=w), P, horizon=40.0)
    assert m["time_to_usable"] is not None


# --------------------------------------------------------------------------- tracking (plan + LQR)
def test_tracking_plan_is_the_plan_on_its_plant_and_corrects_off_it():
    from agents.baselines import make_baseline

    limits = {"command": 0.96, "offset": 1.2, "elastic": 2.0e5}
    track, plan = make_baseline("tracking", P, limits=limits), OptimalPlan(P, limits=limits)
    ro_t, y_t = evaluate_controller(track)
    ro_p, y_p = evaluate_controller(plan)
    # on the design plant the feedback sees no error: the same start
    np.testing.assert_allclose(ro_t.M, ro_p.M, rtol=0, atol=1e-6 * P.M_max)
    assert y_t["time_to_usable"] == y_p["time_to_usable"] < 5.0
    assert np.abs(ro_t.M).max() <= 0.96 * P.M_max * (1 + 1e-12)
    # 20 % heavier payload: the open-loop plan leaves sway, the tracking start is still usable
    heavy = P.replace(m=1.2 * P.m)
    assert evaluate_controller(plan, heavy)[1]["time_to_usable"] is None
    assert evaluate_controller(track, heavy)[1]["time_to_usable"] < 8.0
    assert track.describe()["limits"]["offset"] == 1.2
