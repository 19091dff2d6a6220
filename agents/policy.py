"""Trained SB3 policies as controllers: :func:`load_policy` and :class:`SB3Policy`; as SB3's own
objects: :func:`load_sb3` (``PPO`` and ``VecNormalize`` over :func:`make_sb3_env`'s env).

A model ``X.zip`` saved by ``train.py`` has its VecNormalize statistics at
``X_vecnormalize.pkl`` beside it (else ``vecnormalize.pkl`` in the same folder). Its algorithm
comes from a sidecar ``X.yml`` or the run folder's ``config.yml`` (key ``algo``) when present,
else from trying the known SB3 / sb3-contrib classes in turn.

A model without its statistics is refused (it would see raw observations it was not trained on),
unless its configuration says it was trained without normalisation (``hyperparams.normalize``
false in the sidecar or ``config.yml``) or the caller says so (``raw_obs=True``,
``evaluate.py --raw-obs``).
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np

from agents.residual import ResidualBase, residual_config
from agents.rl.algos import ALGORITHM_TABLE

#: Suffix of the VecNormalize statistics saved beside a model (agents.rl.model.save_model saves them so).
VECNORM_SUFFIX = "_vecnormalize.pkl"
#: The policy shipped as package data (``agents/models/``), evaluated as ``policy`` by default.
SHIPPED_MODEL = "ppo_SlewCrane-v0"
#: Algorithms tried, in order, when no sidecar names one (the table of agents.rl.algos, in its order).
ALGO_ORDER = tuple(s.name for s in ALGORITHM_TABLE)


def _algorithm_classes() -> dict[str, type]:
    import sb3_contrib
    import stable_baselines3 as sb3

    table = {}
    for mod in (sb3, sb3_contrib):
        for name in dir(mod):
            obj = getattr(mod, name)
            if isinstance(obj, type) and hasattr(obj, "load") and hasattr(obj, "predict"):
                table[name.lower()] = obj
    return table


def shipped_model(name: str = SHIPPED_MODEL) -> Path | None:
    """The path of the shipped model ``agents/models/<name>.zip`` (package data, found with
    :mod:`importlib.resources` in a checkout and in an installed wheel alike), ``None`` if absent."""
    from importlib.resources import files

    path = Path(str(files("agents") / "models" / f"{name}.zip"))
    return path if path.is_file() else None


def stats_path(path: Path) -> Path | None:
    """The VecNormalize statistics of model ``path``: ``X_vecnormalize.pkl``, else ``vecnormalize.pkl``,
    else RL Zoo's ``X/vecnormalize.pkl`` beside ``X.zip``, else ``None``."""
    path = Path(path)
    cands = (
        path.with_name(path.stem + VECNORM_SUFFIX),
        path.with_name("vecnormalize.pkl"),
        path.parent / path.stem / "vecnormalize.pkl",
    )
    for cand in cands:
        if cand.is_file():
            return cand
    return None


def _sidecars(path: Path) -> list[dict]:
    """The mappings of a sidecar ``X.yml`` / ``X.yaml`` and of the folder's ``config.yml`` (those present)."""
    import yaml

    path = Path(path)
    found = []
    for cand in (path.with_suffix(".yml"), path.with_suffix(".yaml"), path.with_name("config.yml")):
        if cand.is_file():
            try:
                cfg = yaml.safe_load(cand.read_text())
            except yaml.YAMLError as exc:
                raise ValueError(f"{cand}: not valid YAML ({exc})") from None
            if isinstance(cfg, dict):
                found.append(cfg)
    return found


def trained_env(path: Path) -> tuple[str, Path] | None:
    """The env id a model was trained on, from its card (sidecar ``X.yml`` / ``X.yaml``, else the
    folder's ``config.yml``; key ``env_id``, also under ``config``), and that card's path; ``None``
    if no card names one."""
    import yaml

    path = Path(path)
    for cand in (path.with_suffix(".yml"), path.with_suffix(".yaml"), path.with_name("config.yml")):
        if not cand.is_file():
            continue
        try:
            cfg = yaml.safe_load(cand.read_text())
        except yaml.YAMLError as exc:
            raise ValueError(f"{cand}: not valid YAML ({exc})") from None
        if not isinstance(cfg, dict):
            continue
        for node in (cfg, cfg.get("config")):
            if isinstance(node, dict) and isinstance(node.get("env_id"), str):
                return node["env_id"], cand
    return None


def algo_of(path: Path) -> str | None:
    """The algorithm named by a sidecar ``X.yml`` or the folder's ``config.yml`` (key ``algo``), if any."""
    for cfg in _sidecars(path):
        if cfg.get("algo"):
            return str(cfg["algo"]).lower()
    return None


def _training_config(path: Path) -> tuple[dict, str | None] | None:
    """The first training configuration of model ``path``'s sidecar / ``config.yml`` (a mapping with
    ``hyperparams``, also under ``config``) and its env id; ``None`` if none has one."""
    for cfg in _sidecars(path):
        for node in (cfg, cfg.get("config")):
            if isinstance(node, dict) and isinstance(node.get("hyperparams"), dict):
                return node["hyperparams"], node.get("env_id") or cfg.get("env_id")
    return None


def trained_normalized(path: Path) -> bool | None:
    """Whether the sidecar / ``config.yml`` of model ``path`` says it was trained with observation
    normalisation (``hyperparams.normalize``, also under ``config``); ``None`` if none says."""
    found = _training_config(path)
    if found is None:
        return None
    norm = found[0].get("normalize")
    return bool(norm) and (not isinstance(norm, dict) or bool(norm.get("norm_obs", True)))


def residual_of(path: Path):
    """The base controller (:class:`agents.residual.ResidualBase`) of a residual policy, from the
    ``residual`` hyperparameter, ``env_id`` and ``env_kwargs`` of its sidecar / ``config.yml``;
    ``None`` for a plain policy."""
    found = _training_config(path)
    res = None if found is None else residual_config(found[0].get("residual"))
    if res is None:
        return None
    hp, env_id = found
    if not env_id:
        raise ValueError(f"{path}: a residual policy whose configuration names no env_id")
    return ResidualBase(str(env_id), hp.get("env_kwargs"), **res)


def load_model(
    path: str | Path, algo: str | None = None, env=None, device: str = "cpu"
) -> tuple[Any, Path | None]:
    """Load an SB3 model zip; returns ``(model, path of its VecNormalize statistics or None)``.

    Args:
        algo: algorithm name (``ppo``, ``sac``...); default: from the sidecar, else each known one.

    Raises:
        ValueError: naming the file, if it is missing, corrupted, or no algorithm loads it.
    """
    path = Path(path)
    if path.suffix != ".zip" and path.with_suffix(".zip").is_file():
        path = path.with_suffix(".zip")
    if not path.is_file():
        raise ValueError(f"{path}: no such model file")
    classes = _algorithm_classes()
    algo = (algo or algo_of(path) or "").lower() or None
    if algo is not None and algo not in classes:
        raise ValueError(f"{path}: unknown algorithm {algo!r} (known: {', '.join(sorted(classes))})")
    order = [algo] if algo else [a for a in ALGO_ORDER if a in classes]
    errors = []
    for name in order:
        try:
            return classes[name].load(str(path), env=env, device=device), stats_path(path)
        except Exception as exc:  # noqa: BLE001 - any failure means "not this class / not a model"
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
    raise ValueError(f"{path}: cannot load the model ({'; '.join(errors)[:500]})")


def load_vecnormalize(path: str | Path):
    """The pickled VecNormalize statistics at ``path`` (without a venv; only ``normalize_obs`` is used)."""
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    try:
        with path.open("rb") as fh:
            vn = pickle.load(fh)
    except Exception as exc:  # noqa: BLE001
        raise ValueError(
            f"{path}: cannot read VecNormalize statistics ({type(exc).__name__}: {exc})"
        ) from None
    if not isinstance(vn, VecNormalize):
        raise ValueError(f"{path}: not VecNormalize statistics (got {type(vn).__name__})")
    return vn


class SB3Policy:
    """An SB3 model (plus its observation normalisation) behind the controller protocol.

    Args:
        model: a loaded SB3 / sb3-contrib model.
        vec_normalize: its ``VecNormalize`` (statistics only), or ``None``.
        name: label in tables and plots.
        n_stack: the model's frame stack (SB3's ``VecFrameStack`` over the normalised
            observations, the ``frame_stack`` hyperparameter); ``None``: 1, or inferred from the
            statistics (of one observation) against the model's input.
        residual: the base controller of a residual policy (:class:`agents.residual.ResidualBase`,
            the ``residual`` hyperparameter): the model observes the env's observation with the base's
            action appended and its action is added to the base's; ``None``: a plain policy.
    """

    def __init__(
        self, model, vec_normalize=None, name: str = "policy", n_stack: int | None = None, residual=None
    ):
        self.model = model
        self.vec_normalize = vec_normalize
        self.name = name
        self.residual = residual
        want = tuple(model.observation_space.shape)
        if vec_normalize is not None and getattr(vec_normalize, "norm_obs", False):
            have = tuple(np.shape(vec_normalize.obs_rms.mean))
            if n_stack is None and len(want) == len(have) == 1 and want[0] % have[0] == 0:
                n_stack = want[0] // have[0]
            if want != (have[0] * (n_stack or 1), *have[1:]):
                raise ValueError(
                    f"VecNormalize statistics have shape {have}, the model expects observations {want}"
                )
        self.n_stack = int(n_stack or 1)
        self._stack: np.ndarray | None = None  # (n, n_stack * obs_dim), newest last (VecFrameStack's layout)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's ``predict`` on the normalised (and stacked) observation (SB3 clips the action to the
        action space). With a frame stack, ``episode_start`` (or a first call) starts the stack anew
        (zeros and the observation, as ``VecFrameStack`` does at a reset)."""
        obs = np.asarray(observation, dtype=np.float32)
        base = None
        if self.residual is not None:
            base = self.residual.actions(obs, episode_start)
            obs = self.residual.augment(obs, base)
        if self.vec_normalize is not None:
            obs = self.vec_normalize.normalize_obs(obs)
        if self.n_stack > 1:
            obs = self._stacked(obs, episode_start)
        action, state = self.model.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )
        if base is None:
            return action, state
        executed = self.residual.compose(base, action)
        self.residual.executed(np.reshape(executed, -1))
        return executed, state

    @property
    def obs_extra(self) -> int:
        """Entries the model observes beyond the env's observation (a residual policy's base action)."""
        return 0 if self.residual is None else int(self.residual.n_extra)

    def _stacked(self, obs: np.ndarray, episode_start) -> np.ndarray:
        single = obs.ndim == 1
        o = obs[None] if single else obs
        n, d = o.shape
        if self._stack is None or self._stack.shape[0] != n:
            self._stack = np.zeros((n, self.n_stack * d), np.float32)
            episode_start = np.ones(n, dtype=bool)
        if episode_start is not None:
            self._stack[np.asarray(episode_start, dtype=bool).reshape(n)] = 0.0
        self._stack = np.roll(self._stack, -d, axis=1)
        self._stack[:, -d:] = o
        return self._stack[0].copy() if single else self._stack.copy()

    def rollout(self, params, horizon):
        """Always evaluated through the env."""
        return None

    def __repr__(self) -> str:
        return f"SB3Policy({type(self.model).__name__}, normalized={self.vec_normalize is not None})"


def load_policy(
    path: str | Path,
    algo: str | None = None,
    device: str = "cpu",
    name: str = "policy",
    raw_obs: bool = False,
) -> SB3Policy:
    """Load ``X.zip`` saved by ``train.py`` with its VecNormalize statistics, as a controller.

    Args:
        raw_obs: accept a model without statistics (raw observations), for one trained
            without normalisation whose configuration does not say so.

    Raises:
        ValueError: naming the file, if the model or its statistics are missing, corrupted or
            mismatched; missing statistics are fine only if the model's configuration says it was
            trained without normalisation, or with ``raw_obs``.
    """
    model, stats = load_model(path, algo=algo, device=device)
    if stats is None and not raw_obs and trained_normalized(path) is not False:
        path = Path(path)
        raise ValueError(
            f"{path}: no VecNormalize statistics ({path.stem}{VECNORM_SUFFIX}) beside it; a model trained "
            "with normalisation needs them (a model trained without: --raw-obs)"
        )
    vn = load_vecnormalize(stats) if stats is not None else None
    residual = residual_of(Path(path))
    try:
        return SB3Policy(model, vn, name=name, residual=residual)
    except ValueError as exc:
        raise ValueError(f"{stats}: {exc}") from None


# ----------------------------------------------------------------------------- SB3's own API
def model_path(model: str | Path) -> Path:
    """The zip of ``model``: an env id with a shipped model (``SlewCraneStop-v0``) is its
    ``agents/models/ppo_<id>.zip``; else the path itself (``.zip`` added when only that exists).

    Raises:
        ValueError: naming it, if it is neither a shipped model's env id nor a model file.
    """
    shipped = shipped_model(f"ppo_{model}") if isinstance(model, str) and "/" not in model else None
    if shipped is not None:
        return shipped
    path = Path(model)
    if path.suffix != ".zip" and path.with_suffix(".zip").is_file():
        path = path.with_suffix(".zip")
    if not path.is_file():
        raise ValueError(f"{model}: neither the env id of a shipped model nor a model file")
    return path


def make_sb3_env(model: str | Path, env_id: str | None = None, **env_kwargs):
    """The single Gymnasium env model ``model`` (a path, or a shipped model's env id) acts in through
    SB3's own API: ``gymnasium.make`` of the env on its card (or ``env_id``) with the card's
    ``env_kwargs`` (the sensors, the reward) updated with ``env_kwargs``, wrapped in
    :class:`agents.residual.ResidualEnv` with the card's base for a residual policy (observations
    with the base's action appended; the network's action added to the base's).

    Raises:
        ValueError: if neither the card nor ``env_id`` names the env.
    """
    import gymnasium as gym

    import crane_env  # noqa: F401  (registers the envs)
    from agents.residual import ResidualEnv

    path = model_path(model)
    found = _training_config(path)
    hp, card_env = found if found is not None else ({}, None)
    card_env = card_env or (trained_env(path) or (None,))[0]
    env_id = env_id or card_env
    if env_id is None:
        raise ValueError(f"{path}: no card names the env it was trained on; pass env_id")
    env = gym.make(env_id, **{**(hp.get("env_kwargs") or {}), **env_kwargs})
    base = residual_of(path)
    return env if base is None else ResidualEnv(env, base)


def load_sb3(
    model: str | Path = "SlewCrane-v0",
    env_id: str | None = None,
    n_envs: int = 1,
    device: str = "cpu",
    **env_kwargs,
):
    """Any shipped (or ``train.py``) model as SB3's own objects: ``(model, venv)``.

    ``venv`` is ``DummyVecEnv`` of ``n_envs`` :func:`make_sb3_env` envs under ``VecNormalize.load``
    of the model's statistics (``training`` and ``norm_reward`` off), under ``VecFrameStack`` when
    its card's ``frame_stack`` says so (as ``train.py`` stacked the normalised observations);
    ``model`` is the algorithm's ``load`` onto ``venv`` (SB3 checks the spaces). Then
    ``model.predict(obs, deterministic=True)`` on ``venv``'s observations and ``venv.step`` drive the
    env as :func:`load_policy`'s controller does.

    Args:
        model: a shipped model's env id (``agents/models/ppo_<id>.zip``) or a model zip.
        env_id, env_kwargs: the env (default: the card's) and arguments over the card's
            (e.g. ``randomize=False``: the nominal plant).

    Raises:
        ValueError: as :func:`load_policy` for a missing model or statistics.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

    from agents.rl.config import frame_stack_of

    path = model_path(model)
    venv = DummyVecEnv([lambda: make_sb3_env(path, env_id, **env_kwargs) for _ in range(int(n_envs))])
    stats = stats_path(path)
    if stats is not None:
        venv = VecNormalize.load(str(stats), venv)
        venv.training = False
        venv.norm_reward = False
    elif trained_normalized(path) is not False:
        raise ValueError(f"{path}: no VecNormalize statistics ({path.stem}{VECNORM_SUFFIX}) beside it")
    found = _training_config(path)
    n_stack = frame_stack_of(found[0]) if found is not None else 1
    if n_stack > 1:
        venv = VecFrameStack(venv, n_stack)
    loaded, _ = load_model(path, env=venv, device=device)
    return loaded, venv
