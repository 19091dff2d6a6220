"""The paper's direct start reproduced: paper_peaks.csv and the figures (issue item 6).

One 30 s reproduction per module (a fixture); the checks read what it wrote.
"""

from __future__ import annotations

import csv
import importlib.util
import struct
from pathlib import Path

import numpy as np
import pytest

from crane_env import CraneParams, paper, simulate_direct_start

ROOT = Path(__file__).resolve().parents[1]
P = CraneParams()
#: The issue's rows and their SI units.
EXPECTED_UNITS = {
    "motor_speed": "rad/s",
    "motor_accel": "rad/s^2",
    "crane_speed": "rad/s",
    "crane_accel": "rad/s^2",
    "gripper_speed": "rad/s",
    "gripper_accel": "rad/s^2",
    "payload_speed": "rad/s",
    "payload_accel": "rad/s^2",
    "gripper_sway": "rad",
    "payload_sway": "rad",
    "drive_torque": "N m",
    "elastic_torque": "N m",
    "power": "W",
}
#: The peaks measured at the defaults (docs/physics.md quotes them): (peak, time_s).
MEASURED = {
    "motor_speed": (0.101065, 7.552),
    "motor_accel": (0.337914, 1.365),
    "crane_speed": (0.110907, 5.471),
    "crane_accel": (0.119712, 0.714),
    "gripper_speed": (0.172125, 4.805),
    "gripper_accel": (0.145064, 2.693),
    "payload_speed": (0.166365, 5.242),
    "payload_accel": (0.0766999, 3.438),
    "gripper_sway": (0.168777, 2.782),
    "payload_sway": (0.195464, 3.438),
    "drive_torque": (183120.1, 2.305),
    "elastic_torque": (223649.6, 0.737),
    "power": (13814.46, 2.227),
}


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    result = paper.reproduce_paper(out)
    with open(out / "paper_peaks.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    return out, result, rows


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return struct.unpack(">II", data[16:24])


def test_csv_layout(reproduction):
    out, result, rows = reproduction
    assert rows[0] == ["quantity", "unit", "peak", "time_s"]
    assert [r[0] for r in rows[1:]] == list(EXPECTED_UNITS)
    for name, unit, peak, t in rows[1:]:
        assert unit == EXPECTED_UNITS[name]
        assert np.isfinite(float(peak)) and 0.0 <= float(t) <= 30.0
        assert float(peak) == result["peaks"][name]["peak"]  # full precision in the file
    assert result["csv"] == str(out / "paper_peaks.csv")


def test_peaks_are_the_rollouts_signed_maxima(reproduction):
    """Every peak is the signed extremum of the plain rollout (all occur in the first 8 s)."""
    _, result, _ = reproduction
    r = simulate_direct_start(P, 8.0, 1e-3)
    for name, qty in paper.QUANTITIES.items():
        x = getattr(r, qty.field)
        i = int(np.argmax(np.abs(x)))
        assert result["peaks"][name]["peak"] == pytest.approx(x[i], rel=1e-12), name
        assert result["peaks"][name]["time_s"] == pytest.approx(r.t[i], abs=1e-9), name


def test_peaks_reproduce_the_measured_start(reproduction):
    """Regression: the measured peaks of the paper's direct start at the defaults."""
    _, result, _ = reproduction
    for name, (peak, t) in MEASURED.items():
        assert result["peaks"][name]["peak"] == pytest.approx(peak, rel=1e-5), name
        assert result["peaks"][name]["time_s"] == pytest.approx(t, abs=1.5e-3), name


def test_direct_start_physics(reproduction):
    """What the paper's start shows: the drive peaks near ~190 kN m (not the ~300 kN m Mn would give),
    the motor overshoots synchronous speed, the transmission amplifies the torque, speeds oscillate about
    omega*."""
    _, result, _ = reproduction
    pk = {k: v["peak"] for k, v in result["peaks"].items()}
    assert 1.5e5 < pk["drive_torque"] < 2.2e5
    assert pk["motor_speed"] > P.omega0  # spec §3: why the second-order motor form is singular here
    assert pk["elastic_torque"] > pk["drive_torque"] > P.M0
    assert pk["crane_speed"] > P.omega_star and pk["payload_speed"] > pk["crane_speed"]
    assert abs(result["final_crane_speed"] - P.omega_star) < 0.1 * P.omega_star
    assert result["omega_star"] == P.omega_star


def test_figures_written(reproduction):
    out, result, _ = reproduction
    stems = [s for s, _, _ in paper.TIME_FIGURES] + [paper.PHASE_FIGURE]
    assert [Path(f).name for f in result["figures"]] == [f"{s}.png" for s in stems]
    for stem in stems:
        path = out / f"{stem}.png"
        width, height = _png_size(path)
        assert width >= 600 and height >= 300, stem
        assert path.stat().st_size > 20_000, stem  # a drawn figure, not an empty canvas


def test_step_above_1ms_rejected(tmp_path):
    with pytest.raises(ValueError, match="h must be in"):
        paper.reproduce_paper(tmp_path, h=2e-3)
    with pytest.raises(ValueError, match="h must be in"):
        paper.reproduce_paper(tmp_path, h=-1e-3)
    assert not any(tmp_path.iterdir())


def test_peaks_rejects_batched_rollout():
    r = simulate_direct_start(P, 0.01, 1e-3)
    batched = type(r)(**{k: np.stack([v, v], axis=-1) if k != "t" else v for k, v in r.as_dict().items()})
    with pytest.raises(ValueError, match="single"):
        paper.peaks(batched)


def test_cli_dispatches_to_reproduce_paper(monkeypatch, tmp_path):
    """``python evaluate.py --paper --out DIR`` calls reproduce_paper(DIR)."""
    spec = importlib.util.spec_from_file_location("evaluate_cli", ROOT / "evaluate.py")
    cli = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cli)
    calls = []
    monkeypatch.setattr(paper, "reproduce_paper", lambda out, *a, **k: calls.append(Path(out)) or {})
    assert cli.main(["--paper", "--out", str(tmp_path / "p")]) in (0, None)
    assert calls == [tmp_path / "p"]
