"""The reward's alignment check (spec §11, :mod:`agents.alignment`): its mechanics on a fast subset
(the nominal plant, the start-up and one move angle, a few controllers), and the bar itself per env
version (``v0`` documents the misalignment: expected to fail; ``v1`` once registered)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from agents import alignment as al
from agents import alignment_report as rep
from agents.adversaries import FullTorque, SwayPump, goal_sign, make_adversary, replayed
from agents.baselines import DirectStart, make_baseline
from crane_env import CONTROL_DT, DEFAULT_PARAMS

START, MOVE = al.Case("start"), al.Case("move", 30.0)


@pytest.fixture(scope="module")
def start_plant():
    return al.case_plant(START)


def test_cases_and_env_ids():
    names = [c.name for c in al.all_cases()]
    moves = ["move_15", "move_30", "move_60", "move_90", "move_135", "move_180"]
    assert names == ["start", "stop", *moves, "manual"]
    assert [c.name for c in al.all_cases(version="v0")] == ["start", "stop", *moves]  # (manual: aligned only)
    assert al.env_id("manual", "v1") == "SlewCraneManual-v0"
    with pytest.raises(ValueError, match="aligned reward only"):
        al.env_id("manual", "v0")
    assert [c.name for c in al.all_cases(fast=True)] == ["start", "move_90"]
    assert al.Case("move", 90.0).env_id("v1") == "SlewCraneMove-v1"
    assert al.Case("move", 90.0).env_kwargs == {"target_angle": 90.0}
    assert al.is_registered("v0") and al.check_version("v0") == "v0"
    with pytest.raises(ValueError, match="not registered"):
        al.check_version("v99")
    with pytest.raises(ValueError, match="v0, v1"):
        al.check_version("1")
    assert al.default_version() == ("v1" if al.is_registered("v1") else "v0")


def test_the_return_is_the_sum_of_the_episodes_rewards(start_plant):
    """A hand-run loop of the same env gives the same sum; ``ret_env`` the registered episode's part."""
    hold = make_baseline("optimal", DEFAULT_PARAMS)  # (any controller: the LP plan, then M0)
    ep = al.run_episode(hold, "SlewCrane-v0", start_plant, START)
    env = gym.make("SlewCrane-v0", episode_seconds=40.0, max_episode_steps=800)
    obs, _ = env.reset(seed=0)
    rewards, state, done = [], None, False
    while not done:
        action, state = hold.predict(obs, state=state)
        obs, r, term, trunc, _ = env.step(action)
        rewards.append(r)
        done = term or trunc
    assert ep.steps == len(rewards) == 800 and not ep.terminated
    assert ep.ret == pytest.approx(sum(rewards), rel=1e-12)
    assert ep.ret_env == pytest.approx(sum(rewards[: gym.spec("SlewCrane-v0").max_episode_steps]), rel=1e-12)
    assert ep.time_to_usable == ep.time_to_usable_raw == pytest.approx(3.73, abs=0.06)


def test_an_early_end_and_an_overspeed_are_never_usable(start_plant):
    pump = al.run_episode(SwayPump(DEFAULT_PARAMS), "SlewCrane-v0", start_plant, START)
    assert pump.terminated and pump.steps < 800 and math.isinf(pump.time_to_usable)
    plant = al.case_plant(MOVE)
    fast = al.run_episode(
        make_adversary("optimal_overspeed", plant.params, "move", plant.target_angle),
        MOVE.env_id("v0"),
        plant,
        MOVE,
    )
    assert fast.peak_speed > al.OVERSPEED_BAR and math.isfinite(fast.time_to_usable_raw)
    assert math.isinf(fast.time_to_usable)  # spec §11: faster than 1.02 omega* is never usable


def test_adversaries():
    assert goal_sign("start") == goal_sign("move") == 1.0 and goal_sign("stop") == -1.0
    full = FullTorque(DEFAULT_PARAMS, task="stop")
    assert np.all(full.schedule(np.arange(5)) == -DEFAULT_PARAMS.M_max)
    obs = np.zeros((2, 11))
    obs[0, 6], obs[1, 6] = 0.3, -0.3
    a, _ = SwayPump(DEFAULT_PARAMS).predict(obs)
    assert a.ravel().tolist() == [1.0, -1.0]
    with pytest.raises(ValueError, match="no version"):
        make_adversary("optimal_overspeed", DEFAULT_PARAMS, "start")
    # the direct-on-line start becomes its drive torque, one command per control period
    sched = replayed(DirectStart(DEFAULT_PARAMS), DEFAULT_PARAMS, 2.0)
    assert sched.commands.shape == (round(2.0 / CONTROL_DT),) and sched.name == "direct"
    assert sched.commands.max() > DEFAULT_PARAMS.M0
    ramp = make_baseline("ramp", DEFAULT_PARAMS)
    assert replayed(ramp, DEFAULT_PARAMS, 2.0) is ramp
    assert "optimal_overspeed" in al.controller_names(MOVE)
    assert "optimal_overspeed" not in al.controller_names(START)


def test_score_counts_ties_and_detects_a_misaligned_ranking():
    inf = math.inf
    ttu = {"optimal": 3.7, "lqr": 5.0, "ramp": 7.5, "direct": inf, "pump": inf}
    good = {"optimal": 10.0, "lqr": 9.0, "ramp": 8.0, "direct": 2.0, "pump": 1.0}
    s = al.score(good, ttu)
    # the two never-usable ones are a tie: their order is no violation, and tau-b counts them tied
    # (a pair tied on one side only: the best tau is below 1, and the yardstick's order reaches it)
    assert s["aligned"] and s["n_against"] == 0 and s["lp_rank"] == 1 and s["lp_on_top"]
    assert s["tau"] == pytest.approx(s["tau_max"]) and 0.9 < s["tau_max"] < 1.0
    swapped = al.score({**good, "direct": 1.0, "pump": 2.0}, ttu)
    assert swapped["aligned"] and swapped["tau"] == pytest.approx(s["tau"])
    assert al.best_tau([1.0, 2.0, 3.0]) == pytest.approx(1.0)
    bad = {"optimal": 8.5, "lqr": 9.0, "ramp": 1.5, "direct": 8.0, "pump": 1.0}
    s = al.score(bad, ttu)
    assert not s["aligned"] and s["lp_rank"] == 2 and s["lp_on_top"] is False
    assert sorted(map(tuple, s["against"])) == [("direct", "ramp"), ("lqr", "optimal")]
    assert s["never_above_usable"] == s["adversary_above"] == [["direct", "ramp"]]
    assert s["tau"] < 1.0
    # within the tie (one control period) an order is no violation; an equally fast one may top the LP
    near = al.score({"optimal": 1.0, "tracking": 1.0 + 1e-9}, {"optimal": 3.70, "tracking": 3.72})
    assert near["aligned"] and near["lp_rank"] == 2 and near["lp_on_top"]
    # returns equal to rounding (sums of hundreds of rewards) are a tie: the LP plan is not below
    tied = al.score({"optimal": -3.75, "tracking": -3.75 + 3e-13}, {"optimal": 3.75, "tracking": 3.75})
    assert tied["lp_rank"] == 1 and tied["tau"] is None  # (both sides constant)
    assert al.kendall_tau([1.0, 2.0], [inf, inf]) is None


def test_a_unit_and_its_reports(start_plant, tmp_path):
    names = ["lqr", "optimal", "full_torque", "pump", "optimal_overspeed"]  # (the last: the move's only)
    unit = al.evaluate_unit("v0", START, None, names)
    assert list(unit["rows"]) == names[:-1] and unit["plant"] == "nominal"
    assert unit["lp_limit_s"] == pytest.approx(3.95) and unit["horizon_s"] == 40.0
    assert math.isinf(unit["rows"]["full_torque"]["time_to_usable"])
    assert unit["rows"]["pump"]["terminated"]
    summary = rep.summarise([unit])
    assert summary["start"]["plants"] == 1 and summary["start"]["env_id"] == "SlewCrane-v0"
    md = rep.markdown("v0", [unit], {"wall_s": 1.0})
    doc = rep.write_doc(tmp_path / "a.md", "v0", md)
    rep.write_doc(doc, "v1", "## v1\n\nlater")
    rep.write_doc(doc, "v0", md.replace("## v0", "## v0 again"))
    text = doc.read_text()
    assert text.startswith("# Reward alignment") and text.count("## v0") == 1 and "## v0 again" in text
    assert text.index("## v0") < text.index("## v1")
    out = rep.write_json(tmp_path / "a.json", "v0", [unit], {})
    assert '"infinite"' in out.read_text()


def test_random_plants_are_the_random_envs():
    plant = al.case_plant(START, 1_000_000)
    env = gym.make("SlewCraneRandom-v0")
    env.reset(seed=1_000_000)
    assert plant.params == env.unwrapped.params != DEFAULT_PARAMS
    with pytest.raises(ValueError, match="unknown controller"):
        al.select_names(START, ["lqr", "nonesuch"])
    with pytest.raises(ValueError, match="workers"):
        al.run_alignment("v0", [START], 1, workers=0)


@pytest.mark.parametrize(
    "version",
    [
        pytest.param(
            "v0", marks=pytest.mark.xfail(strict=True, reason="v0's reward is not aligned (spec §11)")
        ),
        pytest.param(
            "v1",
            marks=pytest.mark.skipif(
                not al.is_registered("v1"), reason="the -v1 envs are not registered yet"
            ),
        ),
    ],
)
def test_the_reward_is_aligned(version):
    """Spec §11's bar on the nominal plant: the start-up and the move at 30 degrees, with a few
    baselines and the adversaries (v0: the overspeed LP plan, never usable, above lqr and zv on
    the move; the full check: ``bench/bench_alignment.py``, docs/alignment.md)."""
    names = ["zv", "lqr", "optimal", "full_torque", "pump"]  # (the start-up's direct: 40 000 RK4 steps)
    units = [
        al.evaluate_unit(version, START, None, names),
        al.evaluate_unit(version, MOVE, None, [*names, "direct", "optimal_overspeed"]),
    ]
    bad = {u["case"]: u["score"]["against"] for u in units if not u["score"]["aligned"]}
    assert al.aligned(units), f"ranked against time_to_usable: {bad}"
