"""The package a user installs: a wheel built from the checkout, installed into a fresh virtual
environment outside the source tree, runs ``gym.make``, both console scripts and the shipped policy.

To stay fast the fresh venv reuses the project venv's installed dependencies (a ``.pth`` file
pointing at a folder of links to them, without this project's own editable install) and gets
the wheel with ``pip install --no-deps``. Marked ``slow`` (``-m "not slow"`` deselects it).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What a copy of the checkout to build from leaves out (build products and local state).
_NOT_SOURCE = shutil.ignore_patterns(
    ".venv", ".venv-zoo", ".git", "runs", "out", "build", "*.egg-info", "__pycache__", ".pytest_cache"
)


def _run(
    cmd: list[str], cwd: Path, env: dict[str, str] | None = None, timeout: float = 120
) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, f"{cmd}\nstdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
    return proc


def build_wheel(dest: Path) -> Path:
    """Build the project's wheel (no dependencies, no build isolation) from a copy of the checkout."""
    src = dest / "src"
    shutil.copytree(ROOT, src, ignore=_NOT_SOURCE)
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", dest, src],
        dest,
    )
    (wheel,) = dest.glob("slewcrane-*.whl")
    return wheel


def fresh_venv(path: Path) -> Path:
    """A venv at ``path`` that sees this venv's installed packages except this project; its python."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(path)], check=True)
    deps = path / "deps"
    deps.mkdir()
    sites = [
        Path(p) for p in sys.path if Path(p).name in ("site-packages", "dist-packages") and Path(p).is_dir()
    ]
    for site in sites or [
        Path(sysconfig.get_paths()["purelib"])
    ]:  # in sys.path order: the first of a name wins
        for entry in site.iterdir():
            if entry.name.startswith(("slewcrane", "__editable__", "_virtualenv")) or entry.suffix == ".pth":
                continue  # the project's editable install (and path hooks) must not leak in
            if not (deps / entry.name).exists():
                (deps / entry.name).symlink_to(entry)
    python = path / "bin" / "python"
    purelib = _run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], path
    ).stdout.strip()
    Path(purelib, "_deps.pth").write_text(str(deps) + "\n")
    return python


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_checkout(tmp_path):
    wheel = build_wheel(tmp_path / "dist")
    python = fresh_venv(tmp_path / "venv")
    bindir = python.parent
    _run([python, "-m", "pip", "install", "--no-deps", "--no-index", "-q", wheel], tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(MPLBACKEND="Agg", PATH=f"{bindir}{os.pathsep}{env.get('PATH', '')}")

    code = (
        "import gymnasium as gym, crane_env, agents.baselines, agents.cli; "
        "gym.make('SlewCrane-v0').reset(seed=0); "
        "from agents.policy import shipped_model; print(crane_env.__file__); print(shipped_model())"
    )
    out = _run([python, "-c", code], work, env).stdout.split()
    installed = tmp_path / "venv"
    assert all(Path(p).is_relative_to(installed) for p in out), out  # the wheel's files, not the checkout's
    # the RL Zoo's -conf "$(python -m agents.zoo path ppo)": the wheel's package data, from any folder
    (conf,) = _run([python, "-m", "agents.zoo", "path", "ppo"], work, env).stdout.split()
    assert Path(conf).is_relative_to(installed) and Path(conf).name == "ppo.yml" and Path(conf).is_file()

    _run(
        [
            bindir / "slewcrane-train",
            "--algo",
            "ppo",
            "-n",
            "2048",
            "--n-envs",
            "2",
            "--eval-freq",
            "0",
            "--save-freq",
            "0",
            "--no-final-eval",
            "--no-progress-bar",
            "--out",
            work / "run",
            "--hyperparams",
            "n_steps:256",
            "batch_size:256",
            "n_epochs:1",
        ],
        work,
        env,
    )
    assert (work / "run" / "model.zip").is_file()

    _run(
        [
            bindir / "slewcrane-evaluate",
            "--controllers",
            "direct,optimal",
            "--horizon",
            "20",
            "--no-plots",
            "--out",
            work / "eval",
        ],
        work,
        env,
    )
    metrics = json.loads((work / "eval" / "metrics.json").read_text())
    assert set(metrics) == {"direct", "optimal", "policy"}  # the shipped model, found as package data
    assert metrics["policy"]["time_to_usable"] is not None
