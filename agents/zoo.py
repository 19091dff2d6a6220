"""RL Baselines3 Zoo configurations generated from the project's hyperparameters.

``agents/hyperparams/<algo>.yml`` is in the Zoo's layout but holds keys only ``train.py`` knows
and writes ``activation_fn: tanh``; :func:`zoo_hyperparams` turns it into what
``python -m rl_zoo3.train`` reads, and ``python -m agents.zoo`` rewrites the shipped files
``agents/hyperparams/zoo/<algo>.yml`` (a test checks they are up to date). They are package data:
``python -m agents.zoo path <algo>`` prints the installed file's absolute path, so the Zoo runs
from any folder::

    python -m rl_zoo3.train --algo ppo --env SlewCrane-v0 --gym-packages crane_env \\
        -conf "$(python -m agents.zoo path ppo)"
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path
from typing import Any

import yaml

from agents.rl.algos import TRAINABLE, algorithms
from agents.rl.config import HYPERPARAMS_DIR
from agents.rl.model import _activation

#: Keys of the project's files that the Zoo has no counterpart for; dropped, with what is lost.
DROPPED = {
    "hold_load_init": (
        "the fresh policy's mean action does not start at the torque that holds the load (spec §6)"
    ),
    "demo_starts": "every training episode starts from rest (none part-way through the LP plan)",
    "kickstart": "no imitation of a baseline before RL",
    "horizon_terminal": "SB3's bootstrap gamma V(s_T) at the horizon stays (the aligned reward settles it)",
    "segment_terminal": "a return runs on past a segment's end into the next set-point's draw",
}
#: Keys that make an env's agent something the Zoo cannot train; such env ids are left out.
OMITTED = {"residual": "a residual policy on a classical baseline (agents/residual.py)"}
ZOO_DIR = Path(__file__).resolve().parent / "hyperparams" / "zoo"


def policy_kwargs_code(policy_kwargs: dict[str, Any]) -> str:
    """``policy_kwargs`` as the Python expression the Zoo evaluates, ``activation_fn`` as ``nn.<Class>``.

    Raises:
        ValueError: for an unknown ``activation_fn`` name.
    """

    def code(key: str | None, value: Any) -> str:
        if key == "activation_fn" and isinstance(value, str):
            return f"nn.{_activation(value).__name__}"
        if isinstance(value, dict) and all(isinstance(k, str) and k.isidentifier() for k in value):
            return f"dict({', '.join(f'{k}={code(k, v)}' for k, v in value.items())})"
        return repr(value)

    return code(None, policy_kwargs)


def zoo_hyperparams(algo: str) -> dict[str, dict[str, Any]]:
    """The Zoo's hyperparameters of ``algo`` for every env id of ``agents/hyperparams/<algo>.yml``
    but those with a key of :data:`OMITTED` (:func:`omitted_envs`): the same values, without the
    keys of :data:`DROPPED`, ``policy_kwargs`` as Zoo code."""
    if algo not in algorithms():
        raise ValueError(f"unknown algo {algo!r}; choose from {sorted(algorithms())}")
    table = yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text())
    omitted = omitted_envs(algo)
    out = {}
    for env_id, hp in table.items():
        if env_id in omitted:
            continue
        hp = {k: copy.deepcopy(v) for k, v in hp.items() if k not in DROPPED}  # no YAML aliases between envs
        if hp.get("policy_kwargs"):
            hp["policy_kwargs"] = policy_kwargs_code(hp["policy_kwargs"])
        out[env_id] = hp
    return out


def omitted_envs(algo: str) -> dict[str, str]:
    """The env ids of ``agents/hyperparams/<algo>.yml`` left out of the Zoo's file, with why."""
    table = yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text())
    return {env_id: OMITTED[key] for env_id, hp in table.items() for key in OMITTED if hp.get(key)}


def zoo_yaml(algo: str) -> str:
    """The text of ``agents/hyperparams/zoo/<algo>.yml``: a header saying what is lost, then the YAML."""
    lost = "\n".join(f"#   {key}: {what}" for key, what in DROPPED.items())
    header = (
        f"# RL Baselines3 Zoo hyperparameters for {algo}, generated from agents/hyperparams/{algo}.yml by\n"
        "# `python -m agents.zoo` (do not edit; a test checks it is up to date). Use:\n"
        f"#   python -m rl_zoo3.train --algo {algo} --env SlewCrane-v0 --gym-packages crane_env -conf "
        f'"$(python -m agents.zoo path {algo})"\n'
        "# (`python -m agents.zoo path ALGO` prints this file's installed path: it runs from any folder)\n"
        "# Dropped (train.py only), and so lost under the Zoo:\n"
        f"{lost}\n"
        "# The Zoo also selects its best model by the evaluation reward, not by train.py's yardsticks.\n"
    )
    omitted = omitted_envs(algo)
    if omitted:
        header += "# Left out (train.py only):\n" + "".join(
            f"#   {env_id}: {why}\n" for env_id, why in omitted.items()
        )
    return header + yaml.safe_dump(zoo_hyperparams(algo), sort_keys=False, default_flow_style=None, width=120)


def write_zoo_configs(out_dir: Path = ZOO_DIR, algos: list[str] | None = None) -> list[Path]:
    """Write ``<out_dir>/<algo>.yml`` for ``algos`` (default: every trainable algorithm)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for algo in algos or sorted(algorithms()):
        path = out_dir / f"{algo}.yml"
        path.write_text(zoo_yaml(algo))
        paths.append(path)
    return paths


def zoo_config_path(algo: str) -> Path:
    """The absolute path of the shipped ``agents/hyperparams/zoo/<algo>.yml`` (package data, so the
    installed copy's), what ``-conf`` of ``python -m rl_zoo3.train`` names from any folder.

    Checked against the algorithms' names (:data:`~agents.rl.algos.TRAINABLE`), without loading their
    classes: the command's ``$(...)`` stays quick (no torch).

    Raises:
        ValueError: for an unknown ``algo`` (or a file missing from the installation).
    """
    if algo not in TRAINABLE:
        raise ValueError(f"unknown algo {algo!r}; choose from {sorted(TRAINABLE)}")
    path = ZOO_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"{path} is missing (regenerate it: python -m agents.zoo)")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m agents.zoo",
        description="Write the RL Zoo configurations agents/hyperparams/zoo/<algo>.yml (no command or "
        "'write'), or print one's absolute path ('path ALGO': -conf \"$(python -m agents.zoo path ppo)\")",
    )
    ap.add_argument("command", nargs="?", choices=["write", "path"], default="write")
    ap.add_argument("algo", nargs="?", help="with 'path': the algorithm whose file to print")
    ap.add_argument(
        "--out", type=Path, default=None, help="with 'write': output folder (default: agents/hyperparams/zoo)"
    )
    args = ap.parse_args(argv)
    if args.command == "path":
        if args.algo is None or args.out is not None:
            ap.error("path takes one ALGO and no --out: python -m agents.zoo path ppo")
        try:
            print(zoo_config_path(args.algo))
        except ValueError as e:
            ap.error(str(e))
        return 0
    if args.algo is not None:
        ap.error(f"write takes no ALGO (got {args.algo!r}); a file's path: python -m agents.zoo path ALGO")
    for path in write_zoo_configs(args.out or ZOO_DIR):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
