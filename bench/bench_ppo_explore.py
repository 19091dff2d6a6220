"""PPO from scratch on the -v1 aligned reward: exploration and the learner's returns (issue 20).

A plain SB3 loop (no agents.rl trainer): ``n_envs`` native-vectorised envs under VecNormalize
(observations and rewards), the policy's mean action biased to hold ``M0`` (``hold_load_init``),
the earlier v1 configuration of agents/hyperparams/ppo.yml (n_steps 256, batch 1024, gae_lambda
0.95, log_std_init -1) unless a flag overrides it. Every ``--eval-freq`` steps the deterministic
policy runs one nominal episode (20 s) and the script prints its ``time_to_usable``, ``ratio`` and
return, the share of the training episodes since the last evaluation that ended usable (their
return >= -10: a usable episode returns -time_to_usable), the share of training steps inside the
usable band and the policy's mean action std. docs/experiments.md has the runs
(bench/results_ppo_explore.json).

    python bench/bench_ppo_explore.py --sde --sde-freq -1 --log-std -2            # r01: never usable
    python bench/bench_ppo_explore.py --terminal-horizon --lam 1.0 --n-steps 400 --batch 1600 \
        --out /tmp/r23.json                                                     # r23: usable, 6.1 s at 2 M
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

from agents.rl.envs import horizon_terminal, make_vec_env
from agents.rl.model import hold_load_action, init_hold_load
from crane_env import CraneParams


class TimeObs(VecEnvWrapper):
    """Appends the episode's elapsed share ``t / T`` to the observation (Gymnasium's
    TimeAwareObservation for a VecEnv): the critic can then tell when the horizon's settlement comes."""

    def __init__(self, venv, horizon: int = 400) -> None:
        space = venv.observation_space
        low = np.append(space.low, 0.0).astype(np.float32)
        high = np.append(space.high, 1.0).astype(np.float32)
        super().__init__(venv, observation_space=gym.spaces.Box(low, high, dtype=np.float32))
        self.horizon = horizon
        self.k = np.zeros(venv.num_envs)

    def _obs(self, obs):
        return np.concatenate([obs, (self.k / self.horizon)[:, None]], axis=1).astype(np.float32)

    def reset(self):
        self.k[:] = 0
        return self._obs(self.venv.reset())

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self.k += 1
        for i in np.flatnonzero(dones):
            term = infos[i]["terminal_observation"]
            infos[i]["terminal_observation"] = np.append(term, self.k[i] / self.horizon).astype(np.float32)
        self.k[dones] = 0
        return self._obs(obs), rewards, dones, infos


def evaluate(model, venv: VecNormalize, env_id: str, env_kwargs: dict) -> dict:
    """One deterministic nominal episode: its time_to_usable, ratio, return and last offsets."""
    env = gym.make(env_id, **env_kwargs)
    obs, _ = env.reset(seed=12345)
    ret, done, info, k = 0.0, False, {}, 0
    timed = model.observation_space.shape[0] > env.observation_space.shape[0]
    while not done:
        o = np.append(obs, k / 400.0).astype(np.float32) if timed else obs
        a, _ = model.predict(venv.normalize_obs(o[None]), deterministic=True)
        k += 1
        obs, r, term, trunc, info = env.step(a[0])
        ret += float(r)
        done = term or trunc
    ys = info["yardsticks"]
    return {
        "time_to_usable": float(ys["time_to_usable"]),
        "ratio": float(info["ratio"]),
        "return": ret,
        "d_g": float(info["d_g"]),
        "d_p": float(info["d_p"]),
        "speed": float(info["crane_speed"]),
    }


def action_std(model) -> float:
    """The policy's mean action std (action units) over the last rollout's observations (gSDE: its
    state-dependent std)."""
    obs = model.rollout_buffer.observations.reshape(-1, *model.observation_space.shape)
    with torch.no_grad():
        dist = model.policy.get_distribution(torch.as_tensor(obs[:: max(1, len(obs) // 512)]))
        return float(dist.distribution.stddev.mean())


class Eval(BaseCallback):
    def __init__(self, env_id: str, env_kwargs: dict, every: int, log: list, t0: float) -> None:
        super().__init__()
        self.env_id, self.env_kwargs, self.every, self.log, self.t0 = env_id, env_kwargs, every, log, t0
        self.next = every
        self.returns: list[float] = []
        self.w = CraneParams().omega_star
        self.target = 0.0 if "Stop" in env_id else self.w
        self.n_in = self.n_all = 0

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.returns.append(float(info["episode"]["r"]))
            # the training steps inside the usable band (the crane's speed within 2 %, both offsets 5 cm)
            self.n_all += 1
            if (
                abs(info["crane_speed"] - self.target) <= 0.02 * self.w
                and abs(info["d_g"]) <= 0.05
                and abs(info["d_p"]) <= 0.05
            ):
                self.n_in += 1
        if self.num_timesteps >= self.next:
            self.next += self.every
            ev = evaluate(self.model, self.model.get_env(), self.env_id, self.env_kwargs)
            rets = np.array(self.returns) if self.returns else np.array([np.nan])
            std = action_std(self.model)
            row = {
                "steps": self.num_timesteps,
                "wall": round(time.time() - self.t0, 1),
                **ev,
                "train_usable": float(np.mean(rets >= -10.0)),
                "train_return": float(np.mean(rets)),
                "train_in_band": self.n_in / max(1, self.n_all),
                "std": std,
            }
            self.returns = []
            self.n_in = self.n_all = 0
            self.log.append(row)
            print(json.dumps(row), flush=True)
        return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SlewCrane-v1")
    ap.add_argument("-n", "--steps", type=int, default=2_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-envs", type=int, default=16)
    ap.add_argument("--n-steps", type=int, default=256)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--gamma", type=float, default=0.995)
    ap.add_argument("--lam", type=float, default=0.95)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--ent", type=float, default=0.0)
    ap.add_argument("--clip", type=float, default=0.2)
    ap.add_argument("--net", type=int, nargs="+", default=[64, 64])
    ap.add_argument("--log-std", type=float, default=-1.0)
    ap.add_argument("--sde", action="store_true")
    ap.add_argument("--sde-freq", type=int, default=-1)
    ap.add_argument("--no-hold", action="store_true")
    ap.add_argument("--no-norm-reward", action="store_true")
    ap.add_argument(
        "--reward-config", type=json.loads, default=None, help='JSON, e.g. {"potential_oscillation_lin": 2}'
    )
    ap.add_argument("--terminal-horizon", action="store_true", help="no bootstrap at the 20 s horizon")
    ap.add_argument("--time-obs", action="store_true", help="append t / T to the observation")
    ap.add_argument("--eval-freq", type=int, default=250_000)
    ap.add_argument("--out", default=None, help="JSON file for the settings and the evaluations")
    args = ap.parse_args()
    torch.set_num_threads(1)

    t0 = time.time()
    env_kwargs = {"reward_config": args.reward_config} if args.reward_config else {}
    venv = make_vec_env(args.env, args.n_envs, "native", args.seed, env_kwargs or None)
    if args.terminal_horizon:
        venv = horizon_terminal(venv)
    if args.time_obs:
        venv = TimeObs(venv)
    venv = VecNormalize(venv, gamma=args.gamma, norm_obs=True, norm_reward=not args.no_norm_reward)
    kwargs = {
        "net_arch": {"pi": args.net, "vf": args.net},
        "activation_fn": torch.nn.Tanh,
        "log_std_init": args.log_std,
    }
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=args.n_steps,
        batch_size=args.batch,
        n_epochs=args.epochs,
        gamma=args.gamma,
        gae_lambda=args.lam,
        learning_rate=args.lr,
        clip_range=args.clip,
        ent_coef=args.ent,
        max_grad_norm=0.5,
        use_sde=args.sde,
        sde_sample_freq=args.sde_freq,
        policy_kwargs=kwargs,
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    if not args.no_hold:
        init_hold_load(model, hold_load_action(args.env))
    log: list = []
    print(json.dumps({"args": vars(args), "load": os.getloadavg()}), flush=True)
    model.learn(args.steps, callback=Eval(args.env, env_kwargs, args.eval_freq, log, t0))
    result = {
        "args": vars(args),
        "wall": round(time.time() - t0, 1),
        "load_end": os.getloadavg(),
        "evals": log,
    }
    print(json.dumps({"wall": result["wall"], "load_end": result["load_end"]}), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
