"""evaluate.py and agents.evaluation: the one rollout loop, the reports, the sweep, loading policies."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import evaluate
from agents.baselines import LQRController, OptimalPlan, make_baselines
from agents.evaluation import evaluate_controller, format_table, run_evaluation, sweep, sweep_summary
from agents.policy import SB3Policy, load_policy
from crane_env import DEFAULT_PARAMS, metrics

P = DEFAULT_PARAMS


def test_the_loop_scores_with_the_same_yardsticks_as_the_env():
    c = LQRController()
    r, m = evaluate_controller(c, P, horizon=20.0)
    assert r.t[-1] == pytest.approx(20.0) and r.t[1] == pytest.approx(0.005)  # every RK4 substep
    env = gym.make("SlewCrane-v1", episode_seconds=20.0, max_episode_steps=400, record_substeps=True)
    obs, _ = env.reset()
    state, done = None, False
    while not done:
        a, state = c.predict(obs, state)
        obs, _, term, trunc, info = env.step(a)
        done = term or trunc
    gap = {k: m.pop(k) for k in ("limit_s", "ratio")}  # (the env's optimality gap, spec §11)
    assert gap == pytest.approx({"limit_s": 3.95, "ratio": m["time_to_usable"] / 3.95})
    assert info["yardsticks"] == pytest.approx(metrics.to_info(m), nan_ok=True)
    assert m == metrics.yardsticks(env.unwrapped.rollout(), P)


def test_direct_start_brings_its_own_rollout_from_the_induction_motor():
    r, m = evaluate_controller(make_baselines(P, ["direct"])["direct"], P, horizon=20.0)
    assert r.t[1] == pytest.approx(1e-3)  # the motor model's 1 ms RK4, not the torque drive's
    assert r.M[0] == 0.0 and m["peak_drive_torque"] > 1.5e5  # the motor's own torque, from zero


def test_run_evaluation_writes_json_markdown_and_plots(tmp_path):
    ctrls = make_baselines(P, ["lqr", "optimal"])
    res = run_evaluation(ctrls, P, tmp_path, horizon=20.0)
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data == res and list(data) == ["lqr", "optimal"]
    for row in data.values():  # the yardsticks, then the optimality gap (spec §11)
        assert list(row) == [*metrics.METRIC_UNITS, "limit_s", "ratio"]
        assert row["limit_s"] == pytest.approx(3.95) and row["ratio"] < 1.3
    md = (tmp_path / "metrics.md").read_text()
    assert "| lqr |" in md and "| optimal |" in md and "time_to_usable [s]" in md and "ratio" in md
    for stem in ("speed", "nu1", "nu", "d_p", "drive_torque", "elastic_torque", "overview"):
        assert (tmp_path / f"{stem}.png").stat().st_size > 1000


def test_random_env_episodes_draw_plants_and_average(tmp_path):
    c = LQRController()
    _, m0 = evaluate_controller(c, None, 20.0, env_id="SlewCraneRandom-v0", seed=0)
    _, m1 = evaluate_controller(c, None, 20.0, env_id="SlewCraneRandom-v0", seed=1)
    assert m0 != m1
    res = run_evaluation({"lqr": c}, None, None, 20.0, env_id="SlewCraneRandom-v0", episodes=2, seed=0)
    assert res["lqr"]["peak_drive_torque"] == pytest.approx(
        (m0["peak_drive_torque"] + m1["peak_drive_torque"]) / 2
    )
    assert 0.0 <= res["lqr"]["usable_fraction"] <= 1.0


def test_sweep_keeps_the_nominal_designs_while_the_plant_changes(tmp_path):
    ctrls = {"lqr": LQRController(), "optimal": OptimalPlan()}
    rows = sweep(ctrls, tmp_path, P, horizon=20.0, names=("m",), factors=(1.2,))
    assert [(r["controller"], r["param"], r["factor"]) for r in rows] == [
        ("lqr", "nominal", 1.0),
        ("optimal", "nominal", 1.0),
        ("lqr", "m", 1.2),
        ("optimal", "m", 1.2),
    ]
    heavy = {r["controller"]: r for r in rows if r["param"] == "m"}
    assert heavy["lqr"]["m"] == pytest.approx(2400.0)
    # open loop, the LP plan for 2000 kg leaves a heavier payload swinging (and 5 % short of speed)
    assert heavy["optimal"]["time_to_usable"] is None and heavy["optimal"]["residual_d_p"] > 0.05
    assert heavy["lqr"]["time_to_usable"] is not None  # feedback copes
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    assert len(lines) == 5 and lines[0].startswith("controller,param,factor,m,")
    assert (tmp_path / "sweep_time_to_usable.png").is_file() and (
        tmp_path / "sweep_residual_sway.png"
    ).is_file()
    summary = sweep_summary(rows)
    assert summary["lqr"]["usable_fraction"] == 1.0 and summary["optimal"]["usable_fraction"] == 0.5
    assert "| optimal |" in format_table(summary)


def test_cli_writes_the_report(tmp_path, capsys):
    rc = evaluate.main(
        ["--controllers", "optimal,zv", "--horizon", "20", "--out", str(tmp_path), "--no-model", "--no-plots"]
    )
    assert rc == 0
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert list(data) == ["optimal", "zv"]
    out = capsys.readouterr().out
    assert "| optimal |" in out and "LP limit (design plant): 3.95 s" in out


def test_cli_evaluates_the_baselines_built_on_request(tmp_path):
    rc = evaluate.main(
        [
            "--controllers",
            "robust,adaptive",
            "--horizon",
            "20",
            "--out",
            str(tmp_path),
            "--no-model",
            "--no-plots",
        ]
    )
    assert rc == 0
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert list(data) == ["robust", "adaptive"] and all(r["time_to_usable"] < 4.2 for r in data.values())


def test_cli_plant_overrides_and_errors(tmp_path, capsys):
    rc = evaluate.main(
        [
            "--controllers",
            "optimal",
            "--horizon",
            "20",
            "--param",
            "l=6",
            "--out",
            str(tmp_path),
            "--no-model",
            "--no-plots",
        ]
    )
    assert rc == 0
    # designed for l = 5
    assert json.loads((tmp_path / "metrics.json").read_text())["optimal"]["time_to_usable"] is None
    rc = evaluate.main(
        [
            "--controllers",
            "optimal",
            "--horizon",
            "20",
            "--param",
            "l=6",
            "--redesign",
            "--out",
            str(tmp_path),
            "--no-model",
            "--no-plots",
        ]
    )
    assert rc == 0
    assert json.loads((tmp_path / "metrics.json").read_text())["optimal"]["time_to_usable"] is not None
    for bad, msg in (
        (["--param", "mass=3"], "mass"),
        (["--param", "m"], "NAME=VALUE"),
        (["--controllers", "pid"], "pid"),
        (["--param", "l=-1"], "l must be positive"),
    ):
        assert evaluate.main([*bad, "--out", str(tmp_path), "--no-model"]) == 2
        assert msg in capsys.readouterr().err


# --------------------------------------------------------------------------- SB3 policies
@pytest.fixture(scope="module")
def saved_model(tmp_path_factory):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    folder = tmp_path_factory.mktemp("model")
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("SlewCrane-v0")]), norm_reward=False)
    venv.reset()
    for _ in range(20):  # some statistics
        venv.step(np.array([[0.5]], dtype=np.float32))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, seed=0, device="cpu")
    model.save(folder / "m.zip")
    venv.save(str(folder / "m_vecnormalize.pkl"))
    return folder / "m.zip", model, venv


def test_load_policy_normalises_like_training(saved_model):
    path, model, venv = saved_model
    policy = load_policy(path)
    assert isinstance(policy, SB3Policy) and policy.vec_normalize is not None
    obs, _ = gym.make("SlewCrane-v0").reset()
    a, _ = policy.predict(obs)
    b, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(a, b, atol=1e-6)
    r, m = evaluate_controller(policy, P, horizon=12.0)
    assert r.t[-1] == pytest.approx(12.0) and set(m) == {*metrics.METRIC_UNITS, "limit_s", "ratio"}


def test_load_policy_errors_name_the_file(saved_model, tmp_path):
    path, _, _ = saved_model
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"broken\.zip"):
        load_policy(bad)
    with pytest.raises(ValueError, match=r"nothing\.zip"):
        load_policy(tmp_path / "nothing.zip")
    # statistics of another observation space
    import pickle

    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    other = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    (tmp_path / "m.zip").write_bytes(path.read_bytes())
    with (tmp_path / "m_vecnormalize.pkl").open("wb") as fh:
        pickle.dump(other, fh)
    with pytest.raises(ValueError, match=r"m_vecnormalize\.pkl"):
        load_policy(tmp_path / "m.zip")
    # a sidecar naming the algorithm is obeyed
    (tmp_path / "m_vecnormalize.pkl").unlink()
    (tmp_path / "config.yml").write_text("algo: sac\n")
    with pytest.raises(ValueError, match=r"m\.zip"):
        load_policy(tmp_path / "m.zip")
    # without statistics: refused, unless the run's configuration says normalize off (or raw_obs)
    (tmp_path / "config.yml").write_text("algo: ppo\n")
    with pytest.raises(ValueError, match="no VecNormalize statistics"):
        load_policy(tmp_path / "m.zip")
    assert load_policy(tmp_path / "m.zip", raw_obs=True).vec_normalize is None
    (tmp_path / "config.yml").write_text("algo: ppo\nhyperparams: {normalize: false}\n")
    assert load_policy(tmp_path / "m.zip").vec_normalize is None
