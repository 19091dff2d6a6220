"""The stop and the move (spec §8): tasks behind one interface, their envs, LP limits and direct baselines."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import crane_env  # (registers the envs)
from agents.baselines import make_baseline, make_baselines
from agents.baselines.direct import direct_move_commands, direct_stop_commands
from agents.baselines.optimal import PlanLimits, lp_plan, lp_steps
from agents.evaluation import evaluate_controller
from crane_env import DEFAULT_PARAMS, metrics, task
from crane_env.env import SlewCraneEnv, SlewCraneMoveEnv, SlewCraneStopEnv, state_from_observation
from crane_env.tasks import MoveTask, make_task
from crane_env.tasks.base import rigid_inertia
from crane_env.vector_env import SlewCraneMoveVectorEnv, SlewCraneStopVectorEnv

P = DEFAULT_PARAMS
W = P.omega_star
NEW_IDS = ["SlewCraneStop-v1", "SlewCraneStopRandom-v1", "SlewCraneMove-v1", "SlewCraneMoveRandom-v1"]


# --------------------------------------------------------------------------- registration, checkers
def test_registered_specs_of_the_new_tasks():
    """Every id is one registry entry of the one env class (no env subclass per task): the task's name
    and the variant's arguments."""
    for env_id, name, steps in (("SlewCraneStop-v0", "stop", 400), ("SlewCraneMove-v0", "move", 1200)):
        for eid, randomize in ((env_id, False), (env_id.replace("-v0", "Random-v0"), True)):
            spec = gym.spec(eid)
            assert spec.entry_point == "crane_env.env:SlewCraneEnv"
            assert spec.vector_entry_point == "crane_env.vector_env:SlewCraneVectorEnv"
            assert spec.max_episode_steps == steps
            assert spec.kwargs["task"] == name
            assert spec.kwargs.get("randomize", False) is randomize
    assert type(gym.make("SlewCraneMove-v0", target_angle=90).unwrapped) is SlewCraneEnv


@pytest.mark.parametrize("env_id", NEW_IDS)
def test_gymnasium_and_sb3_checkers_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
        sb3_check_env(gym.make(env_id), warn=True)


def test_cards_describe_each_env():
    import crane_env.tasks.move
    import crane_env.tasks.stop

    for doc in (SlewCraneEnv.__doc__, crane_env.tasks.stop.__doc__, crane_env.tasks.move.__doc__):
        for section in (
            "## Description",
            "## Action Space",
            "## Observation Space",
            "## Rewards",
            "## Starting State",
            "## Episode End",
            "## Arguments",
        ):
            assert section in doc


# --------------------------------------------------------------------------- start states, observations
def test_stop_starts_in_steady_slewing_and_holding_m0_keeps_it():
    env = SlewCraneStopEnv()
    obs, info = env.reset(seed=0)
    x = env.state
    np.testing.assert_allclose(x[4:8], W)
    assert x[0] - x[1] == pytest.approx(P.M0 / P.c) and x[8] == P.M0
    # speed error from rest: 1
    assert obs[0] == pytest.approx(1.0) and info["crane_speed"] == pytest.approx(W)
    for _ in range(40):
        obs, *_ = env.step(np.array([P.M0 / P.M_max]))
    np.testing.assert_allclose(env.state[4:8], W, rtol=1e-9)  # an equilibrium of eq. 16 under M0
    assert env.state[1] == pytest.approx(W * 40 * 0.05)


def test_move_observes_what_is_left_to_go_in_the_task_frame():
    env = SlewCraneMoveEnv(target_angle=90)
    obs, _ = env.reset(seed=0)
    assert env.target_angle == pytest.approx(math.pi / 2)
    assert obs.shape == (13,) and obs in env.observation_space
    assert obs[11] == pytest.approx(P.rho * math.pi / 2 / 10.0, rel=1e-6) and obs[12] == pytest.approx(1.0)
    # absolute
    np.testing.assert_allclose(env.state, crane_env.dynamics.initial_state(P, "torque"), atol=1e-12)
    x = state_from_observation(obs, P, W, env.task)
    np.testing.assert_allclose(x, env.frame_state, atol=1e-5)  # beta from the target, rebuilt
    obs, _ = env.reset(options={"target_angle": 30})
    assert env.target_angle == pytest.approx(math.radians(30))
    drawn = SlewCraneMoveEnv(target_angle_range=(20, 40))
    angles = [math.degrees(drawn.reset(seed=s)[0] is not None and drawn.target_angle) for s in range(20)]
    assert min(angles) >= 20 and max(angles) <= 40 and len(set(np.round(angles, 6))) == 20


@pytest.mark.parametrize(
    "make", [lambda: SlewCraneStopEnv(reward="v0"), lambda: SlewCraneMoveEnv(target_angle=45, reward="v0")]
)
def test_observation_reward_and_yardsticks_follow_the_batched_definitions(make):
    env = make()
    t = env.task
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(60):
        m_prev = env.frame_state[8] / P.M_max
        obs, r, *_ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        y = task.outputs(env.frame_state, P, W, t)
        np.testing.assert_allclose(obs, task.observation(y, t), atol=1e-6)
        assert r == pytest.approx(
            float(task.reward_from_outputs(y, m_prev, env.config.reward_config, t)), abs=1e-9
        )
        assert r == pytest.approx(task.reward(list(y), m_prev, env.config.reward_config, t), abs=1e-9)


def test_move_reward_pulls_to_the_target_and_charges_the_overspeed():
    t = MoveTask()
    cfg = task.RewardConfig.coerce(None, task.RewardConfig(**t.reward_defaults))
    x_far = t.initial_state(P, W, math.radians(90))
    x_near = t.initial_state(P, W, math.radians(10))
    r = [task.reward_from_outputs(task.outputs(x, P, W, t), P.M0 / P.M_max, cfg, t) for x in (x_far, x_near)]
    assert r[1] > r[0]
    fast = x_near.copy()
    fast[4:8] = 1.1 * W
    slow = x_near.copy()
    slow[4:8] = 0.9 * W
    r_fast, r_slow = (
        task.reward_from_outputs(task.outputs(x, P, W, t), P.M0 / P.M_max, cfg, t) for x in (fast, slow)
    )
    assert r_slow > r_fast  # 10 % over the limit costs 5 band units
    with pytest.raises(ValueError, match="w_position_log needs a task with a target position"):
        SlewCraneEnv(reward_config={"w_position_log": 1.0})


# --------------------------------------------------------------------------- vector == single
@pytest.mark.parametrize(
    "vec_cls, single, kwargs",
    [
        (SlewCraneStopVectorEnv, SlewCraneStopEnv, {}),
        (SlewCraneMoveVectorEnv, SlewCraneMoveEnv, {"target_angle": 20}),
    ],
)
def test_vector_env_equals_single_envs_step_for_step(vec_cls, single, kwargs):
    n = 3
    vec = vec_cls(n, episode_seconds=2.0, autoreset_mode="SameStep", episode_yardsticks=True, **kwargs)
    singles = [single(episode_seconds=2.0, **kwargs) for _ in range(n)]
    obs, _ = vec.reset(seed=0)
    for i, env in enumerate(singles):
        np.testing.assert_allclose(obs[i], env.reset(seed=0)[0], atol=1e-7)
    rng = np.random.default_rng(3)
    for k in range(60):  # 40-step episodes: an autoreset
        a = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        ov, rv, tv, trv, iv = vec.step(a)
        for i, env in enumerate(singles):
            o, r, term, trunc, info = env.step(a[i])
            assert (
                r == pytest.approx(rv[i], rel=1e-12, abs=1e-10) and term == tv[i] and trunc == trv[i]
            )  # (potentials of hundreds of s cancel)
            if term or trunc:
                np.testing.assert_allclose(iv["final_obs"][i], o, atol=1e-6)
                want = info["yardsticks"]
                got = {kk: v[i] for kk, v in iv["final_info"]["yardsticks"].items() if not kk.startswith("_")}
                assert set(got) == set(want)
                for kk in want:
                    assert got[kk] == pytest.approx(want[kk], rel=1e-7, abs=1e-9, nan_ok=True)
                env.reset()
            else:
                np.testing.assert_allclose(ov[i], o, atol=1e-6)
        if k < 39:
            np.testing.assert_allclose(vec.states, [e.state for e in singles], rtol=1e-10, atol=1e-10)


def test_move_vector_env_draws_each_envs_target():
    vec = SlewCraneMoveVectorEnv(4)
    obs, _ = vec.reset(seed=5)
    angles = np.degrees(vec.target_angles)
    assert len(set(np.round(angles, 6))) == 4 and np.all((angles >= 15) & (angles <= 180))
    np.testing.assert_allclose(obs[:, 11], P.rho * vec.target_angles / 10.0, rtol=1e-6)
    np.testing.assert_allclose(vec.states[:, 1], 0.0, atol=1e-12)  # every crane at rest at beta = 0


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"target_angle": 0}, "target_angle"),
        ({"target_angle": -30}, "target_angle"),
        ({"target_angle": 400}, "target_angle"),
        ({"target_angle": float("nan")}, "target_angle"),
        ({"target_angle": "ninety"}, "target_angle"),
        ({"target_angle": True}, "target_angle"),
        ({"target_angle_range": (90, 30)}, "low <= high"),
        ({"target_angle_range": (0, 30)}, "target_angle_range"),
        ({"target_angle_range": 30}, "target_angle_range"),
    ],
)
def test_bad_target_angles_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SlewCraneMoveEnv(**kwargs)
    with pytest.raises(ValueError, match=match):
        SlewCraneMoveVectorEnv(2, **kwargs)


@pytest.mark.parametrize(
    "options", [{"target_angle": -1}, {"target_angle": float("inf")}, {"target_angle": [90]}]
)
def test_bad_target_angle_options_raise(options):
    with pytest.raises(ValueError, match="target_angle"):
        SlewCraneMoveEnv().reset(options=options)


def test_target_angle_is_an_option_of_the_move_only():
    with pytest.raises(ValueError, match="unknown reset option"):
        SlewCraneStopEnv().reset(options={"target_angle": 90})
    with pytest.raises(ValueError, match="unknown reset option"):
        SlewCraneEnv().reset(options={"target_angle": 90})
    with pytest.raises(ValueError, match="unknown task"):
        make_task("brake")


# ------------------------------------------------------------------------- the LP limit, the direct baselines
@pytest.mark.parametrize(
    "name, deg, free_ends",
    [
        ("stop", None, None),
        ("move", 30.0, None),
        ("move", 60.0, None),
        ("move", 100.0, 6.0),
        ("move", 101.3, 6.0),
    ],
)
def test_lp_plans_end_at_the_terminal_state_with_zero_residual_and_keep_the_speed_limit(name, deg, free_ends):
    theta = 0.0 if deg is None else math.radians(deg)
    plan = lp_plan(P, task=name, theta=theta, limits=PlanLimits(free_ends=free_ends))
    assert plan.terminal_error < 1e-6
    env = gym.make(
        make_task(name).env_id,
        **({} if deg is None else {"target_angle": deg}),
        episode_seconds=plan.seconds + 12.0,
        max_episode_steps=round((plan.seconds + 12.0) / 0.05),
    )
    env.reset(seed=0)
    for u in plan.commands:
        env.step(np.array([u / P.M_max]))
    x = env.unwrapped.state
    np.testing.assert_allclose(x[4:8], 0.0, atol=1e-9)  # every rate zero
    assert x[0] - x[1] == pytest.approx(P.M0 / P.c, abs=1e-9) and x[8] == pytest.approx(P.M0, rel=1e-7)
    np.testing.assert_allclose(x[1:4], x[1], atol=1e-9)  # ropes vertical
    if deg is not None:
        assert x[1] == pytest.approx(theta, abs=1e-8)  # at the target
        beta_d = env.unwrapped.rollout().beta_d
        assert beta_d.max() <= W * (1 + 1e-6)  # the speed limit at every control step
    for _ in range(200):  # after the plan, M0 holds everything still
        env.step(np.array([P.M0 / P.M_max]))
    y = env.unwrapped.yardsticks()
    assert y["time_to_usable"] is not None and y["time_to_usable"] <= plan.seconds
    assert max(y["residual_d_g"], y["residual_d_p"]) < 1e-6


def test_a_move_plan_with_free_ends_holds_the_cruise_and_is_the_fewest_periods_of_its_family():
    """PlanLimits.free_ends: the commands between the plan's first and last free_ends seconds are M0;
    the plan is as long as the LP's where that leaves every command free, and otherwise the fewest
    periods whose farthest plan reaches the target (the target between the farthest reaches of one
    period less and of its own length: the mixture of the two plans)."""
    from agents.baselines.optimal import _farthest
    from crane_env import CONTROL_DT, N_SUBSTEPS

    limits = PlanLimits(free_ends=6.0)
    assert lp_plan(P, task="move", theta=math.radians(30), limits=limits).steps == lp_steps(
        P, task="move", theta=math.radians(30)
    )
    theta = math.radians(100.0)
    plan = lp_plan(P, task="move", theta=theta, limits=limits)
    # (the shorter plan of the mixture frees one more)
    np.testing.assert_array_equal(plan.commands[120:-121], P.M0)
    far = lambda K: _farthest(P, W, CONTROL_DT, N_SUBSTEPS, limits, make_task("move"), K)[0]  # noqa: E731
    assert far(plan.steps - 1) < theta <= far(plan.steps) + 1e-12
    assert plan.steps >= lp_steps(P, task="move", theta=theta)  # (no plan is shorter than the LP limit)


def test_lp_limits_of_the_new_tasks_are_below_the_rigid_bounds_only_by_the_swing():
    stop = lp_plan(P, task="stop").seconds
    assert rigid_inertia(P) * W / (P.M_max + P.M0) < stop < 2 * rigid_inertia(P) * W / (P.M_max + P.M0) + 2.0
    move = lp_plan(P, task="move", theta=math.radians(30)).seconds
    assert make_task("move").min_time(P, W, math.radians(30), P.M_max) < move


def _rigid_end(commands: np.ndarray, r0: list[float]) -> np.ndarray:
    """The rigid crane (J_tot beta'' = M - M0, M' = (M_cmd - M)/tau_M) under held commands, by
    scipy's DOP853 (independent of the baselines' exact discretisation), then 5 s of M0."""
    J, dt = rigid_inertia(P), 0.05
    cmds = np.r_[commands, np.full(100, P.M0)]

    def rhs(t, r):
        u = cmds[min(int(t / dt), len(cmds) - 1)]
        return [r[1], (r[2] - P.M0) / J, (u - r[2]) / P.tau_M]

    r = np.array(r0, dtype=float)
    for k in range(len(cmds)):  # piecewise: one solve per period (the command jumps between them)
        r = solve_ivp(rhs, (k * dt, (k + 1) * dt), r, method="DOP853", rtol=1e-11, atol=1e-13).y[:, -1]
    return r


@pytest.mark.parametrize("deg", [15.0, 90.0, 180.0])
def test_direct_move_brings_a_rigid_crane_to_rest_at_theta(deg):
    theta = math.radians(deg)
    u = direct_move_commands(P, W, theta)
    assert u.max() == P.M_max and u.min() == -P.M_max  # full torque up, full braking
    r = _rigid_end(u, [0.0, 0.0, P.M0])
    assert r[0] == pytest.approx(theta, abs=1e-6) and abs(r[1]) < 1e-8
    assert P.rho * abs(r[0] - theta) < 1e-4  # well inside the 5 cm band


def test_direct_stop_brings_a_rigid_crane_to_rest():
    u = direct_stop_commands(P, W)
    assert np.all(u[:-1] == -P.M_max)  # the brake in one go, then the period it stands in
    r = _rigid_end(u, [0.0, W, P.M0])
    assert abs(r[1]) < 1e-8


@pytest.mark.parametrize("name, deg", [("stop", None), ("move", 90.0)])
def test_direct_baselines_leave_the_load_swinging_and_the_plan_does_not(name, deg):
    theta = 0.0 if deg is None else math.radians(deg)
    t = make_task(name)
    options = None if deg is None else {"target_angle": deg}
    horizon = t.horizon(P, W, theta)
    out = {
        n: evaluate_controller(c, P, horizon, env_id=t.env_id, options=options)[1]
        for n, c in make_baselines(P, ["direct", "optimal"], task=t, theta=theta).items()
    }
    assert out["direct"]["time_to_usable"] is None and out["direct"]["residual_d_p"] > 1.0  # metres of swing
    assert out["optimal"]["time_to_usable"] is not None and out["optimal"]["residual_d_p"] < 1e-6
    assert "t95" not in out["direct"] and ("stopping_angle" in out["direct"]) == (name == "stop")
    # the yardsticks, then the env's optimality gap where it reports one (spec §11: not for a drawn target)
    gap = ["limit_s", "ratio"] if deg is None else []
    assert list(out["direct"]) == [*metrics.metric_units(t), *gap]


def test_baselines_refuse_a_task_they_have_no_design_for_and_the_direct_baseline_fits_each():
    from agents.base import Controller

    assert type(make_baseline("direct", P, task="stop")).__name__ == "DirectStop"
    assert type(make_baseline("direct", P, task="move", theta=1.0)).__name__ == "DirectMove"

    class StartOnly(Controller):
        name = "start_only"
        tasks = ("start",)

    StartOnly(P)
    with pytest.raises(ValueError, match="supports the tasks start, not 'stop'"):
        StartOnly(P, task="stop")


def test_the_moves_overspeed_trip_ends_the_episode_where_the_speed_passes_it():
    """overspeed_trip=0.02: terminated at the first step with beta' > 1.02 w (single and vector env
    alike); without it the same full-torque episode runs on past the speed limit."""
    from crane_env.vector_env import SlewCraneMoveVectorEnv

    full = np.ones((1,), np.float32)
    ends = []
    for trip in (0.02, None):
        env = gym.make("SlewCraneMove-v0", target_angle=180, overspeed_trip=trip)
        env.reset(seed=0)
        speeds = []
        for k in range(400):  # noqa: B007 (k, the last step's, is read after the loop)
            _, _, terminated, truncated, info = env.step(full)
            speeds.append(info["crane_speed"] / env.unwrapped.target_speed)
            if terminated or truncated:
                break
        ends.append((k, speeds))
    (k_trip, s_trip), (k_free, s_free) = ends
    assert s_trip[-1] > 1.02 and max(s_trip[:-1]) <= 1.02 and k_free > k_trip and max(s_free) > 1.02
    venv = SlewCraneMoveVectorEnv(2, target_angle=180, overspeed_trip=0.02)
    venv.reset(seed=0)
    for _ in range(k_trip + 1):
        _, _, terminated, _, _ = venv.step(np.ones((2, 1), np.float32))
    assert terminated.all()
    with pytest.raises(ValueError, match="overspeed_trip"):
        gym.make("SlewCraneMove-v0", overspeed_trip=-0.1)
