"""Distributed tuning on a real PostgreSQL server: two ``train.py --optimize`` workers share one
study; one is killed in the middle of a trial; the study goes on, every finished trial is kept,
and the killed one is marked FAIL by the heartbeat (``--heartbeat``), not left RUNNING.

A throwaway PostgreSQL 15 server is started in a temporary folder on a free local port (as an
unprivileged user when run as root: ``initdb`` refuses root). Skipped, saying why, only if the
server binaries or the driver are missing.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PG_BIN = Path(os.environ.get("PG_BIN", "/usr/lib/postgresql/15/bin"))
HEARTBEAT = 1  # s; a silent trial is stale after 2 s


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _as_server_user(cmd: list[str]) -> list[str]:
    """``cmd`` run as ``nobody`` when we are root (PostgreSQL refuses to run as root)."""
    return ["runuser", "-u", "nobody", "--", *cmd] if os.geteuid() == 0 else cmd


@pytest.fixture(scope="module")
def postgres_url():
    if not (PG_BIN / "initdb").is_file() or not (PG_BIN / "pg_ctl").is_file():
        pytest.skip(f"PostgreSQL server binaries not found in {PG_BIN} (set PG_BIN)")
    pytest.importorskip(
        "psycopg", reason="the PostgreSQL driver (psycopg, requirements.lock) is not installed"
    )
    if os.geteuid() == 0 and shutil.which("runuser") is None:
        pytest.skip("running as root without runuser: cannot start PostgreSQL as an unprivileged user")
    base = Path(tempfile.mkdtemp(prefix="slewcrane-pg-"))
    data, log = base / "data", base / "server.log"
    if os.geteuid() == 0:
        import pwd

        nobody = pwd.getpwnam("nobody")
        os.chown(base, nobody.pw_uid, nobody.pw_gid)
    port = _free_port()
    try:
        subprocess.run(
            _as_server_user(
                [
                    str(PG_BIN / "initdb"),
                    "-D",
                    str(data),
                    "-U",
                    "postgres",
                    "--auth=trust",
                    "-E",
                    "UTF8",
                    "--locale=C",
                    "--no-sync",
                ]
            ),
            check=True,
            capture_output=True,
            timeout=60,
        )
        opts = f"-p {port} -k {base} -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=50"
        subprocess.run(
            _as_server_user(
                [
                    str(PG_BIN / "pg_ctl"),
                    "-D",
                    str(data),
                    "-l",
                    str(log),
                    "-o",
                    opts,
                    "-w",
                    "-t",
                    "30",
                    "start",
                ]
            ),
            check=True,
            capture_output=True,
            timeout=60,
        )
    except subprocess.CalledProcessError as exc:
        shutil.rmtree(base, ignore_errors=True)
        raise RuntimeError(f"could not start PostgreSQL: {exc.stderr.decode()[-800:]}") from None
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(
            _as_server_user([str(PG_BIN / "pg_ctl"), "-D", str(data), "-m", "immediate", "stop"]),
            capture_output=True,
            timeout=60,
        )
        shutil.rmtree(base, ignore_errors=True)


def _worker(url: str, out: Path, n_trials: int, log: Path) -> subprocess.Popen:
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        "--algo",
        "ppo",
        "--optimize",
        "--storage",
        url,
        "--study-name",
        "shared",
        "--n-trials",
        str(n_trials),
        "--heartbeat",
        str(HEARTBEAT),
        "--out",
        str(out),
        "-n",
        "1024",
        "--n-envs",
        "2",
        "--eval-freq",
        "512",
        "--eval-horizon",
        "10",
        "--save-freq",
        "0",
        "--no-progress-bar",
        "--torch-threads",
        "1",
    ]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=log.open("w"), stderr=subprocess.STDOUT)


@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")
def test_a_killed_worker_loses_no_trial_and_its_trial_is_marked_failed(postgres_url, tmp_path):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out = tmp_path / "tune"  # one folder for both workers (trial_<N> folders are the study's numbers)
    victim = _worker(postgres_url, out, 100, tmp_path / "victim.log")
    survivor = None
    tags = {"victim": f":{victim.pid}"}
    RUNNING = optuna.trial.TrialState.RUNNING
    # one storage (one connection pool) for all the polls: a storage per poll left its pooled
    # connections open until the server refused more ("too many clients already")
    poll = optuna.storages.RDBStorage(postgres_url)

    def running(tag: str):
        try:
            study = optuna.load_study(study_name="shared", storage=poll)
        except KeyError:  # not created yet
            return []
        return [
            t
            for t in study.get_trials(deepcopy=False, states=(RUNNING,))
            if t.user_attrs.get("worker", "").endswith(tag)
        ]

    def wait_for(tag: str, log: str) -> None:
        deadline = time.time() + 45
        while not running(tag):
            assert time.time() < deadline, (tmp_path / log).read_text()[-2000:]
            time.sleep(0.3)

    killed, killed_at = None, 0.0
    try:
        wait_for(tags["victim"], "victim.log")
        survivor = _worker(postgres_url, out, 3, tmp_path / "survivor.log")  # both workers in trials at once
        tags["survivor"] = f":{survivor.pid}"
        wait_for(tags["survivor"], "survivor.log")
        wait_for(tags["victim"], "victim.log")
        killed = running(tags["victim"])[0].number
        victim.send_signal(signal.SIGKILL)  # in the middle of a trial, no clean-up
        victim.wait(timeout=10)
        killed_at = time.time()
        assert survivor.wait(timeout=60) == 0, (tmp_path / "survivor.log").read_text()[-2000:]
    finally:
        for proc in (survivor, victim):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        poll.engine.dispose()
    victim_tag = tags["victim"]
    storage = optuna.storages.RDBStorage(
        postgres_url, heartbeat_interval=HEARTBEAT, grace_period=2 * HEARTBEAT
    )
    study = optuna.load_study(study_name="shared", storage=storage)
    later = [
        t
        for t in study.trials
        if t.datetime_start is not None and t.datetime_start.timestamp() > killed_at + 2 * HEARTBEAT + 0.5
    ]
    if later:  # a trial started after the grace period: its worker marked the dead one FAIL
        assert study.trials[killed].state == optuna.trial.TrialState.FAIL
    optuna.storages.fail_stale_trials(study)  # (what the next worker's next trial would do)
    states = {t.number: t.state for t in study.trials}
    assert states[killed] == optuna.trial.TrialState.FAIL, states
    finished = {n: s for n, s in states.items() if n != killed}
    assert finished and all(
        s in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED) for s in finished.values()
    ), states
    survivor_trials = [t for t in study.trials if not t.user_attrs.get("worker", "").endswith(victim_tag)]
    assert len(survivor_trials) == 3  # the study went on with the survivor's trials, all kept
    assert any(t.number > killed for t in survivor_trials)  # ... after the kill
