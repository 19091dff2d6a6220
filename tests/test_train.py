"""train.py and agents.rl: smoke training per algorithm, what a run leaves, resume, interrupt, bad files.

Smoke runs are a few thousand steps; full training belongs to train.py and bench/.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import evaluate
import train
from agents import rl
from agents.policy import load_policy

ROOT = Path(__file__).resolve().parents[1]

#: Per-algorithm overrides that make a smoke run cheap (few gradient steps, tiny buffers).
SMOKE = {
    "ppo": {"n_steps": 64, "batch_size": 128, "n_epochs": 2},
    "a2c": {"n_steps": 8},
    "trpo": {"n_steps": 64, "batch_size": 128},
    "recurrentppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 1},
    "sac": {
        "learning_starts": 256,
        "buffer_size": 4096,
        "gradient_steps": 1,
        "train_freq": 16,
        "batch_size": 64,
    },
    "td3": {
        "learning_starts": 256,
        "buffer_size": 4096,
        "gradient_steps": 1,
        "train_freq": 16,
        "batch_size": 64,
    },
    "tqc": {
        "learning_starts": 256,
        "buffer_size": 4096,
        "gradient_steps": 1,
        "train_freq": 16,
        "batch_size": 64,
    },
}


def smoke_config(algo: str, out: Path, n: int = 2048, **kw) -> rl.TrainConfig:
    defaults = dict(
        algo=algo,
        n_timesteps=n,
        n_envs=4,
        eval_freq=1024,
        eval_horizon=20.0,
        save_freq=1024,
        out=out,
        hyperparams=SMOKE[algo],
        final_evaluation=False,
    )
    return rl.TrainConfig(**{**defaults, **kw})


def test_every_algorithm_has_hyperparameters_for_both_envs():
    for algo in rl.algorithms():
        for env_id in ("SlewCrane-v0", "SlewCraneRandom-v0"):
            hp = rl.load_hyperparams(algo, env_id)
            assert hp["n_timesteps"] > 0 and hp["n_envs"] >= 1
            assert hp["policy"] == ("MlpLstmPolicy" if algo == "recurrentppo" else "MlpPolicy")


def test_overrides_parse_numbers_lists_and_nested_keys():
    got = rl.parse_overrides(
        ["learning_rate:3e-4", "n_steps:128", "policy_kwargs.net_arch:[32, 32]", "use_sde:true"]
    )
    assert got == {
        "learning_rate": 3e-4,
        "n_steps": 128,
        "policy_kwargs": {"net_arch": [32, 32]},
        "use_sde": True,
    }
    hp = rl.load_hyperparams("ppo", "SlewCrane-v0", got)
    assert hp["policy_kwargs"]["net_arch"] == [32, 32] and hp["policy_kwargs"]["activation_fn"] == "tanh"
    with pytest.raises(ValueError, match="key:value"):
        rl.parse_overrides(["learning_rate=3e-4"])
    with pytest.raises(ValueError, match="unknown algo"):
        rl.load_hyperparams("dqn", "SlewCrane-v0")
    with pytest.raises(ValueError, match="no hyperparameters for env"):
        rl.load_hyperparams("ppo", "CartPole-v1")


def test_a_linear_schedule_in_rl_zoo_format_reaches_sb3_and_a_bad_one_is_named():
    from agents.rl.model import _algo_kwargs

    kw = _algo_kwargs("ppo", {"learning_rate": "lin_3e-4", "clip_range": 0.2, "n_envs": 4}, 1)
    lr = kw["learning_rate"]
    assert lr(1.0) == pytest.approx(3e-4) and lr(0.5) == pytest.approx(1.5e-4) and lr(0.0) == 0.0
    assert kw["clip_range"] == 0.2 and "n_envs" not in kw
    for bad in ("cos_3e-4", "lin_x", "lin_-1"):
        with pytest.raises(ValueError, match="learning_rate: expected a number, lin_"):
            _algo_kwargs("ppo", {"learning_rate": bad}, 1)
    from stable_baselines3 import PPO

    from agents.validation import check_hyperparams

    assert check_hyperparams("ppo", PPO, {"learning_rate": "lin_3e-4"}, ())["learning_rate"] == "lin_3e-4"
    with pytest.raises(ValueError, match="clip_range: expected a number, lin_"):
        check_hyperparams("ppo", PPO, {"clip_range": "lin_0"}, ())
    for key in ("hold_load_init", "horizon_terminal", "segment_terminal"):  # the flags: true or false
        with pytest.raises(ValueError, match=f"hyperparameter {key} must be true or false"):
            check_hyperparams("ppo", PPO, {key: "yes"}, rl.SPECIAL_KEYS)


def test_an_entropy_schedule_decays_ppo_ent_coef_and_sac_refuses_one(tmp_path):
    from stable_baselines3 import PPO, SAC

    from agents.rl.model import _algo_kwargs
    from agents.validation import check_hyperparams

    assert check_hyperparams("ppo", PPO, {"ent_coef": "lin_0.01"}, ())["ent_coef"] == "lin_0.01"
    assert _algo_kwargs("ppo", {"ent_coef": "lin_0.01"}, 1)["ent_coef"] == pytest.approx(0.01)
    with pytest.raises(ValueError, match=r"ent_coef: a schedule .* on-policy"):
        check_hyperparams("sac", SAC, {"ent_coef": "lin_0.1"}, ())
    assert check_hyperparams("sac", SAC, {"ent_coef": "auto_0.1"}, ())["ent_coef"] == "auto_0.1"
    hp = {**SMOKE["ppo"], "ent_coef": "lin_0.01"}  # 8 rollouts: the last update set 1/8 left (one behind)
    summary = rl.train(smoke_config("ppo", tmp_path / "ent", hyperparams=hp, save_freq=0))
    model = PPO.load(Path(summary["run_dir"]) / "model.zip")
    rollout = SMOKE["ppo"]["n_steps"] * 4
    assert model.ent_coef == pytest.approx(0.01 * (1 - (2048 - rollout) / 2048))


def test_a_step_schedule_holds_its_value_then_zero_and_switches_ppo_entropy_bonus_off(tmp_path):
    from stable_baselines3 import PPO

    from agents.rl.model import _algo_kwargs
    from agents.validation import check_hyperparams, schedule

    step = schedule("ent_coef", "step_0.01_0.6")  # progress remaining: 1 at the start, 0 at the end
    assert [step(p) for p in (1.0, 0.5, 0.41, 0.4, 0.0)] == [0.01, 0.01, 0.01, 0.0, 0.0]
    assert _algo_kwargs("ppo", {"learning_rate": "step_3e-4_1"}, 1)["learning_rate"](0.0) == 3e-4
    assert check_hyperparams("ppo", PPO, {"ent_coef": "step_0.01_0.6"}, ())["ent_coef"] == "step_0.01_0.6"
    for bad in ("step_0.01", "step_0.01_0", "step_0.01_1.5", "step_-1_0.5", "step_x_0.5", "step_0.01_0.5_1"):
        with pytest.raises(ValueError, match=r"ent_coef: expected a number, lin_.* or step_"):
            schedule("ent_coef", bad)
    hp = {**SMOKE["ppo"], "ent_coef": "step_0.01_0.5"}  # 8 rollouts: the bonus on for the first 4 updates
    summary = rl.train(smoke_config("ppo", tmp_path / "ent", hyperparams=hp, save_freq=0))
    assert PPO.load(Path(summary["run_dir"]) / "model.zip").ent_coef == 0.0


@pytest.mark.parametrize("algo", sorted(SMOKE))
def test_smoke_training_saves_a_model_that_evaluate_loads(algo, tmp_path):
    summary = rl.train(smoke_config(algo, tmp_path / algo))
    run = Path(summary["run_dir"])
    assert summary["timesteps"] >= 2048 and not summary["interrupted"]
    for name in (
        "model.zip",
        "model_vecnormalize.pkl",
        "best_model.zip",
        "best_model_vecnormalize.pkl",
        "config.yml",
        "evaluations.npz",
        "eval_yardsticks.csv",
        "summary.yml",
    ):
        assert (run / name).is_file(), name
    assert sorted(p.name for p in (run / "checkpoints").glob("*.zip")) == ["ckpt_1024.zip", "ckpt_2048.zip"]
    header = (run / "eval_yardsticks.csv").read_text().splitlines()[0].split(",")
    assert {"usable_fraction", "within_target", "beats_direct", "time_to_usable"} <= set(header)
    assert {"ratio", "wall_time_s"} <= set(header)  # (the learning curve of bench/bench_algorithms.py)
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["algo"] == algo and cfg["n_timesteps"] == 2048 and cfg["hyperparams"]["n_envs"] >= 1
    # evaluate.py takes the model as the `policy` controller
    out = tmp_path / "eval"
    assert (
        evaluate.main(
            [
                "--model",
                str(run / "best_model.zip"),
                "--controllers",
                "lqr",
                "--horizon",
                "20",
                "--no-plots",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"lqr", "policy"}
    assert np.isfinite(metrics["policy"]["peak_drive_torque"])
    # shipped as agents/models/ holds its models: the zip, its statistics and its card
    from agents.runs import ship

    zipped = ship(run, tmp_path / "models", source="a smoke run")
    shipped = yaml.safe_load(zipped.with_suffix(".yml").read_text())
    assert (
        zipped.name == f"{algo}_{cfg['env_id']}.zip"
        and zipped.with_name(zipped.stem + "_vecnormalize.pkl").is_file()
    )
    assert (
        shipped["source"] == "a smoke run" and shipped["config"] == cfg and shipped["training_steps"] == 2048
    )
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "config.yml").write_text((run / "config.yml").read_text())
    with pytest.raises(ValueError, match=r"best_model\.zip: missing"):
        ship(bare, tmp_path / "models", source="x")


def test_best_model_order_puts_fast_starts_first_then_yardsticks_beaten():
    def summary(ttu, within, beaten, usable=1.0, reward=0.0):
        return {
            "usable_fraction": usable,
            "within_target": within,
            "beats_direct": beaten,
            "time_to_usable": ttu,
            "mean_reward": reward,
        }

    fast_kick = summary(4.6, 1.0, 10)  # within 1.5x the LP limit, but kicks the drive torque
    fast_clean = summary(5.1, 1.0, 11)
    slow_gentle = summary(7.5, 0.0, 0)  # outside the target: its yardsticks do not count
    never = summary(40.0, 0.0, 0, usable=0.0, reward=1e9)
    ranked = sorted([never, slow_gentle, fast_kick, fast_clean], key=rl.selection_score, reverse=True)
    assert ranked == [fast_clean, fast_kick, slow_gentle, never]
    # the aligned reward's envs: the time is the task, the yardsticks beaten only break a tie
    by_time = sorted(ranked, key=lambda s: rl.selection_score(s, by_time=True), reverse=True)
    assert by_time == [fast_kick, fast_clean, slow_gentle, never]


def test_a_move_that_breaks_the_speed_limit_is_not_on_target():
    """The move's best-model selection: a move usable in time but more than 2 % above omega* is off
    target (its yardsticks do not count), as spec §8's limit says; the other tasks have no limit."""
    from crane_env.tasks import make_task

    move, start, w = make_task("move"), make_task("start"), 0.1
    ok = {"time_to_usable": 20.0, "peak_speed": 1.019 * w}
    fast = {"time_to_usable": 19.0, "peak_speed": 1.03 * w}
    assert rl.on_target_case(ok, 30.0, move, w) and not rl.on_target_case(fast, 30.0, move, w)
    assert not rl.on_target_case({"time_to_usable": 31.0, "peak_speed": w}, 30.0, move, w)
    assert not rl.on_target_case({"time_to_usable": None, "peak_speed": w}, 30.0, move, w)
    assert rl.on_target_case({"time_to_usable": 4.0}, 6.0, start, w)


def test_a_resumed_run_keeps_its_best_score_from_the_log(tmp_path):
    log = tmp_path / "eval_yardsticks.csv"
    assert rl.best_logged_score(log) == (-float("inf"),)
    keys = "timesteps,usable_fraction,within_target,beats_direct,time_to_usable,residual_offset,mean_reward"
    log.write_text(f"{keys}\n1000,1,0,0,7.5,0.01,10\n2000,1,1,11,5.1,0.001,20\n3000,0,0,0,40,0.8,30\n")
    assert rl.best_logged_score(log) == (1.0, 1.0, 11.0, -5.1, 20.0)
    old = tmp_path / "old.csv"  # the format before within_target / beats_direct: no score to restore
    old.write_text(
        "timesteps,usable_fraction,time_to_usable,residual_offset,mean_reward\n1000,1,4.6,0.001,300\n"
    )
    assert rl.best_logged_score(old) == (-float("inf"),)


def test_hold_load_init_starts_from_the_motionless_policy(tmp_path):
    cfg = smoke_config("ppo", tmp_path / "run", n=256, eval_freq=0, save_freq=0)
    model, *_ = rl.build(cfg)
    obs = model.get_env().reset()
    action, _ = model.predict(obs, deterministic=True)
    p = rl.gym.spec("SlewCrane-v0").kwargs.get("params")
    hold = rl.hold_load_action("SlewCrane-v0")
    assert p is None and hold == pytest.approx(25750.0 / 190000.0)
    np.testing.assert_allclose(action, hold, atol=0.05)  # the fresh net's output is near its bias


def test_resume_continues_with_the_same_step_count(tmp_path):
    first = rl.train(smoke_config("ppo", tmp_path / "run", n=2048))
    ckpt = Path(first["run_dir"]) / "checkpoints" / "ckpt_1024.zip"
    again = rl.train(smoke_config("ppo", tmp_path / "run", n=3072, resume=ckpt))
    assert again["timesteps"] == 3072
    cfg = yaml.safe_load((tmp_path / "run" / "config.yml").read_text())
    assert cfg["resumed_from"] == str(ckpt)
    # a run folder resumes from its latest checkpoint
    assert rl._checkpoint_of(tmp_path / "run").name == "ckpt_3072.zip"


def test_same_seed_same_result(tmp_path):
    a = rl.train(smoke_config("ppo", tmp_path / "a", n=1024, eval_freq=0, save_freq=0))
    b = rl.train(smoke_config("ppo", tmp_path / "b", n=1024, eval_freq=0, save_freq=0))
    pa, pb = (load_policy(Path(s["run_dir"]) / "model.zip") for s in (a, b))
    obs = np.random.default_rng(0).normal(size=(32, 11)).astype(np.float32)
    np.testing.assert_array_equal(pa.predict(obs)[0], pb.predict(obs)[0])


def test_ctrl_c_saves_a_checkpoint_and_exits_cleanly(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        "--algo",
        "ppo",
        "-n",
        "100000000",
        "--n-envs",
        "4",
        "--eval-freq",
        "0",
        "--save-freq",
        "0",
        "--no-progress-bar",
        "--out",
        str(out),
        "--hyperparams",
        "n_steps:64",
        "batch_size:128",
        "n_epochs:1",
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / "config.yml").exists() and time.time() < deadline:  # training has started
        time.sleep(0.2)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "resume with" in err
    assert not (out / ".train.lock").exists()  # (removed once the checkpoint is saved)
    ckpts = list((out / "checkpoints").glob("ckpt_*.zip"))
    assert len(ckpts) == 1 and (out / "checkpoints" / (ckpts[0].stem + "_vecnormalize.pkl")).is_file()
    steps = int(ckpts[0].stem.split("_")[1])
    resumed = rl.train(
        smoke_config(
            "ppo",
            out,
            n=steps + 256,
            resume=out,
            eval_freq=0,
            save_freq=0,
            hyperparams={"n_steps": 64, "batch_size": 128, "n_epochs": 1},
        )
    )
    assert resumed["timesteps"] >= steps + 256


def test_bad_model_files_give_clear_errors(tmp_path):
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"this is not a zip file")
    with pytest.raises(ValueError, match=r"broken\.zip"):
        load_policy(bad)
    with pytest.raises(ValueError, match="no such"):
        rl.train(smoke_config("ppo", tmp_path / "r", resume=tmp_path / "missing.zip"))
    assert train.main(["--resume", str(bad), "--out", str(tmp_path / "r2"), "-n", "64"]) == 2


def test_cli_rejects_bad_values(capsys):
    with pytest.raises(SystemExit) as exit_:
        train.main(["--algo", "ppo", "-n", "0"])
    assert exit_.value.code == 2 and "--n-timesteps: must be >= 1" in capsys.readouterr().err
    assert train.main(["--algo", "ppo", "--hyperparams", "oops"]) == 2
    with pytest.raises(SystemExit):
        train.main(["--algo", "dqn"])


def test_optuna_study_runs_and_stores_trials(tmp_path):
    optuna = pytest.importorskip("optuna")
    cfg = smoke_config("ppo", tmp_path / "tune", n=512, eval_freq=256, save_freq=0)
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = rl.optimize(cfg, n_trials=2, storage=storage, study_name="smoke")
    assert len(study.trials) == 2
    again = optuna.load_study(study_name="smoke", storage=storage)
    assert len(again.trials) == 2 and all(t.state.is_finished() for t in again.trials)


def test_the_algorithm_table_gives_the_trainer_the_load_order_and_the_search_spaces():
    from agents.policy import ALGO_ORDER
    from agents.rl.algos import ALGORITHM_TABLE

    assert ALGO_ORDER == tuple(s.name for s in ALGORITHM_TABLE)
    assert ALGO_ORDER == ("ppo", "sac", "td3", "tqc", "a2c", "trpo", "ddpg", "ars", "recurrentppo", "crossq")
    assert sorted(rl.algorithms()) == ["a2c", "ppo", "recurrentppo", "sac", "td3", "tqc", "trpo"]
    assert all((rl.HYPERPARAMS_DIR / f"{algo}.yml").is_file() for algo in rl.algorithms())

    class FirstChoice:  # an Optuna trial that takes the lowest value of every range
        def __init__(self):
            self.names: list[str] = []

        def suggest_float(self, name, low, high, log=False):
            self.names.append(name)
            return low

        def suggest_categorical(self, name, choices):
            self.names.append(name)
            return choices[0]

    trial = FirstChoice()
    hp = rl.sample_hyperparams(trial, "ppo")
    assert trial.names == [
        "learning_rate",
        "gamma",
        "net_width",
        "n_steps",
        "gae_lambda",
        "log_std_init",
        "batch_size",
        "clip_range",
        "n_epochs",
        "ent_coef",
    ]
    assert hp["policy_kwargs"] == {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "log_std_init": -2.5}
    trial = FirstChoice()
    hp = rl.sample_hyperparams(trial, "sac")
    assert trial.names == ["learning_rate", "gamma", "net_width", "batch_size", "tau"]
    assert hp == {
        "learning_rate": 5e-5,
        "gamma": 0.99,
        "batch_size": 128,
        "tau": 0.005,
        "policy_kwargs": {"net_arch": [64, 64]},
    }


def test_training_reward_keeps_the_anti_sway_optimum_and_punishes_swinging_at_speed():
    """The training weights (hyperparams env_kwargs) rank zero-residual starts first, like the
    env's default reward, but put swinging at speed (the direct start) below standing still."""
    import crane_env
    from crane_env.env import SlewCraneEnv
    from test_env import HOLD, P, run, zero_residual_plan  # noqa: F401

    weights = rl.load_hyperparams("ppo", "SlewCrane-v0")["env_kwargs"]["reward_config"]
    direct = crane_env.simulate_direct_start(P, 20.0, 1e-3).M[::50][:400] / P.M_max
    starts = {
        "fast": zero_residual_plan(P, 80),
        "slow": zero_residual_plan(P, 160),
        "direct": direct,
        "hold": [],
    }
    R = {}
    for name, actions in starts.items():
        env = SlewCraneEnv(reward="v0", reward_config=weights)  # (the -v0 envs' weights)
        env.reset()
        R[name] = run(env, actions, 400)[0].sum()
    assert R["fast"] > R["slow"] > R["hold"] > R["direct"]
    for algo in rl.algorithms():  # every algorithm trains on the same reward
        assert rl.load_hyperparams(algo, "SlewCrane-v0")["env_kwargs"]["reward_config"] == weights


def test_subproc_workers_find_the_env():
    """SubprocVecEnv's workers start fresh (forkserver): the id ``crane_env:SlewCrane-v0`` registers the env
    there."""
    venv = rl.make_vec_env("SlewCrane-v0", 2, "subproc", seed=0)
    try:
        assert venv.reset().shape == (2, 11)
        _, rewards, _, infos = venv.step(np.full((2, 1), 0.2, np.float32))
        assert rewards.shape == (2,) and infos[0]["time"] == pytest.approx(0.05)
    finally:
        venv.close()


def test_frame_stack_trains_and_evaluates_the_last_k_observations(tmp_path):
    """frame_stack: k (RL Zoo's key): SB3's VecFrameStack over the normalised observations in training;
    the loaded policy stacks the same way in the evaluation loop (k inferred from the statistics)."""
    from stable_baselines3.common.vec_env import VecFrameStack

    from agents.policy import load_policy
    from agents.rl import TrainConfig, build, frame_stack_of

    cfg = TrainConfig(
        env_id="SlewCrane-v0",
        n_timesteps=512,
        n_envs=2,
        eval_freq=0,
        out=tmp_path / "run",
        hyperparams={"frame_stack": 3, "n_steps": 128, "batch_size": 64, "demo_starts": None},
    )
    model, _, _, run_dir = build(cfg)
    assert isinstance(model.get_env(), VecFrameStack) and model.observation_space.shape == (33,)
    model.learn(256)
    from agents.rl import save_model

    save_model(model, run_dir / "best_model")
    policy = load_policy(run_dir / "best_model.zip")
    assert policy.n_stack == 3
    obs = np.zeros(11, np.float32)
    _a1, _ = policy.predict(obs, episode_start=np.ones(1, bool))
    assert policy._stack.shape == (1, 33) and np.array_equal(policy._stack[0, :22], np.zeros(22))
    for bad in (0, 2.5, "4"):
        with pytest.raises(ValueError, match="frame_stack"):
            frame_stack_of({"frame_stack": bad})


def test_ctrl_c_is_caught_even_when_inherited_as_ignored(tmp_path):
    """A training started with SIGINT ignored (the background of a non-interactive shell, a test
    runner's worker) still stops at Ctrl-C with its checkpoint."""
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        "--algo",
        "ppo",
        "-n",
        "100000000",
        "--n-envs",
        "2",
        "--eval-freq",
        "0",
        "--save-freq",
        "0",
        "--no-progress-bar",
        "--out",
        str(out),
        "--hyperparams",
        "n_steps:64",
        "batch_size:64",
        "n_epochs:1",
    ]
    ignore = lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)  # noqa: E731 (in the child, before exec)
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ignore
    )
    deadline = time.time() + 120
    while not (out / "config.yml").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError("SIGINT was ignored: the training ran on") from None
    assert proc.returncode == 130 and "resume with" in err
