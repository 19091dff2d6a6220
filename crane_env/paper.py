"""Reproduction of the reference paper's direct-on-line start (issue item 6; spec §1-3).

:func:`reproduce_paper` simulates the direct start from eq. 17 at the given parameters,
writes the paper's figures as PNG files and the peak of every plotted quantity to
``paper_peaks.csv``. ``python evaluate.py --paper --out DIR`` is a thin CLI over it.

The figures follow the paper's arrangement: one figure per panel group (motor, crane's
rotating part, gripper, payload: speed and acceleration each; rope deviations; phase
portraits; driving and elastic torque; drive power), panels sharing the time axis.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .params import CraneParams
from .simulate import Rollout, simulate_direct_start

#: The paper's step must resolve the motor's ~50 Hz electromagnetic mode (spec §3).
MAX_STEP = 1e-3
PEAKS_FILE = "paper_peaks.csv"
PEAKS_HEADER = ("quantity", "unit", "peak", "time_s")


@dataclass(frozen=True)
class Quantity:
    """One reported channel: the :class:`~crane_env.simulate.Rollout` field, its SI unit and how it is
    plotted."""

    field: str
    unit: str
    label: str
    plot_scale: float = 1.0
    plot_unit: str | None = None

    @property
    def axis_label(self) -> str:
        """Axis label with the plotted unit."""
        return f"{self.label} [{self.plot_unit or self.unit}]"


#: The quantities of ``paper_peaks.csv``, in its row order. Speeds and accelerations are
#: those of alpha, beta, phi, psi (spec §1); sways are nu1, nu of eq. 5.
QUANTITIES: dict[str, Quantity] = {
    "motor_speed": Quantity("alpha_d", "rad/s", r"motor speed $\dot\alpha$"),
    "motor_accel": Quantity("alpha_dd", "rad/s^2", r"motor accel. $\ddot\alpha$", plot_unit="rad/s$^2$"),
    "crane_speed": Quantity("beta_d", "rad/s", r"crane speed $\dot\beta$"),
    "crane_accel": Quantity("beta_dd", "rad/s^2", r"crane accel. $\ddot\beta$", plot_unit="rad/s$^2$"),
    "gripper_speed": Quantity("phi_d", "rad/s", r"gripper speed $\dot\varphi$"),
    "gripper_accel": Quantity("phi_dd", "rad/s^2", r"gripper accel. $\ddot\varphi$", plot_unit="rad/s$^2$"),
    "payload_speed": Quantity("psi_d", "rad/s", r"payload speed $\dot\psi$"),
    "payload_accel": Quantity("psi_dd", "rad/s^2", r"payload accel. $\ddot\psi$", plot_unit="rad/s$^2$"),
    "gripper_sway": Quantity("nu1", "rad", r"gripper rope $\nu_1$"),
    "payload_sway": Quantity("nu", "rad", r"payload rope $\nu$"),
    "drive_torque": Quantity("M", "N m", "driving torque $M$", 1e-3, "kN m"),
    "elastic_torque": Quantity("Mc", "N m", "elastic torque $M_c$", 1e-3, "kN m"),
    "power": Quantity("P", "W", r"drive power $P = M\dot\alpha$", 1e-3, "kW"),
}

#: Time-series figures: file stem, title, the quantities stacked top to bottom.
TIME_FIGURES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("fig_motor", "Motor (drive links), reduced to the slewing axis", ("motor_speed", "motor_accel")),
    ("fig_crane", "Crane's rotating part", ("crane_speed", "crane_accel")),
    ("fig_gripper", "Gripper", ("gripper_speed", "gripper_accel")),
    ("fig_payload", "Payload", ("payload_speed", "payload_accel")),
    ("fig_rope_deviations", "Rope deviations from the vertical (eq. 5)", ("gripper_sway", "payload_sway")),
    (
        "fig_torques",
        "Driving torque and elastic torque in the transmission",
        ("drive_torque", "elastic_torque"),
    ),
    ("fig_power", "Drive power", ("power",)),
)
PHASE_FIGURE = "fig_phase_portraits"


def peaks(rollout: Rollout) -> dict[str, dict[str, Any]]:
    """Signed maximum of every :data:`QUANTITIES` channel over a single rollout.

    The signed maximum is the sample of largest magnitude, sign kept (for the direct
    start every channel's largest excursion is positive).

    Returns:
        ``{quantity: {"unit": SI unit, "peak": value, "time_s": time of the peak}}``.
    """
    out = {}
    for name, qty in QUANTITIES.items():
        x = getattr(rollout, qty.field)
        if x.ndim != 1:
            raise ValueError(f"rollout must be a single (unbatched) rollout, {qty.field} has shape {x.shape}")
        i = int(np.argmax(np.abs(x)))
        out[name] = {"unit": qty.unit, "peak": float(x[i]), "time_s": float(rollout.t[i])}
    return out


def write_peaks_csv(table: dict[str, dict[str, Any]], path: Path) -> None:
    """Write :func:`peaks`' table as CSV with header ``quantity,unit,peak,time_s`` (SI units)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(PEAKS_HEADER)
        for name, row in table.items():
            w.writerow([name, row["unit"], repr(row["peak"]), repr(round(row["time_s"], 9))])


def reproduce_paper(
    out_dir: str | Path,
    params: CraneParams | None = None,
    t_end: float = 30.0,
    h: float = 1e-3,
) -> dict[str, Any]:
    """Simulate the paper's direct start (eq. 17, RK4 step ``h``) and write its figures and peaks.

    Args:
        out_dir: output directory (created if missing).
        params: crane parameters; the defaults of spec §2 if ``None``.
        t_end: simulated time [s].
        h: RK4 step [s], at most :data:`MAX_STEP` (1 ms).

    Returns:
        ``{"peaks": peaks table (see :func:`peaks`), "csv": path of paper_peaks.csv,
        "figures": list of PNG paths, "t_end": t_end, "h": h, "omega_star": target speed,
        "final_crane_speed": beta' at t_end}``.

    Raises:
        ValueError: if ``h`` exceeds 1 ms or is not positive, or ``t_end`` is not a whole
            number of steps.
    """
    h = float(h)
    if not (np.isfinite(h) and 0.0 < h <= MAX_STEP):
        raise ValueError(
            f"h must be in (0, {MAX_STEP}] s to resolve the motor's electromagnetic mode, got {h!r}"
        )
    p = CraneParams() if params is None else params
    rollout = simulate_direct_start(p, t_end, h)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = peaks(rollout)
    csv_path = out / PEAKS_FILE
    write_peaks_csv(table, csv_path)
    figures = plot_paper_figures(rollout, p, table, out)
    return {
        "peaks": table,
        "csv": str(csv_path),
        "figures": [str(f) for f in figures],
        "t_end": float(t_end),
        "h": h,
        "omega_star": p.omega_star,
        "final_crane_speed": float(rollout.beta_d[-1]),
    }


# --------------------------------------------------------------------------- figures
def plot_paper_figures(
    rollout: Rollout, p: CraneParams, table: dict[str, dict[str, Any]], out_dir: Path
) -> list[Path]:
    """Draw the paper's figures of a direct start into ``out_dir`` as PNGs; returns their paths."""
    from matplotlib.figure import Figure  # lazy: matplotlib only when figures are drawn; no pyplot state

    paths = []
    t = rollout.t
    for stem, title, names in TIME_FIGURES:
        fig = Figure(figsize=(7.0, 1.2 + 2.3 * len(names)), layout="constrained")
        axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
        for ax, name in zip(axes, names, strict=True):
            qty = QUANTITIES[name]
            ax.plot(t, getattr(rollout, qty.field) * qty.plot_scale, color="C0", lw=1.0)
            pk = table[name]
            ax.plot(
                pk["time_s"],
                pk["peak"] * qty.plot_scale,
                "o",
                color="C3",
                ms=4,
                label=f"peak {pk['peak'] * qty.plot_scale:.4g} {qty.plot_unit or qty.unit} "
                f"at {pk['time_s']:.3f} s",
            )
            _reference_lines(ax, name, p, qty)
            ax.set_ylabel(qty.axis_label)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8, framealpha=0.8)
        axes[-1].set_xlabel("time t [s]")
        axes[-1].set_xlim(t[0], t[-1])
        fig.suptitle(f"{title}: direct start")
        paths.append(_save(fig, out_dir / f"{stem}.png"))
    paths.append(_save(_phase_portraits(rollout), out_dir / f"{PHASE_FIGURE}.png"))
    return paths


def _reference_lines(ax, name: str, p: CraneParams, qty: Quantity) -> None:
    """Dashed guides: synchronous and target speed on speed panels, ``M0`` on torque panels."""
    if name.endswith("_speed"):
        ax.axhline(p.omega_star, color="k", ls="--", lw=0.8, label=rf"$\omega^*$ = {p.omega_star:.5f} rad/s")
        if name == "motor_speed":
            ax.axhline(p.omega0, color="C2", ls=":", lw=0.8, label=rf"$\omega_0$ = {p.omega0} rad/s")
    elif name.endswith("_torque"):
        ax.axhline(
            p.M0 * qty.plot_scale,
            color="k",
            ls="--",
            lw=0.8,
            label=f"$M_0$ = {p.M0 * qty.plot_scale:g} {qty.plot_unit}",
        )


def _phase_portraits(rollout: Rollout):
    """Phase portraits of the payload relative to the crane's rotating part and to the gripper."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(10.0, 4.6), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    pairs = (
        (
            ax1,
            rollout.beta - rollout.psi,
            rollout.beta_d - rollout.psi_d,
            r"$\beta-\psi$",
            r"$\dot\beta-\dot\psi$",
            "relative to the crane's rotating part",
        ),
        (
            ax2,
            rollout.phi - rollout.psi,
            rollout.phi_d - rollout.psi_d,
            r"$\varphi-\psi$",
            r"$\dot\varphi-\dot\psi$",
            "relative to the gripper",
        ),
    )
    for ax, x, v, xsym, vsym, what in pairs:
        ax.plot(x, v, color="C0", lw=0.7)
        ax.plot(x[0], v[0], "o", color="C2", ms=5, label=f"t = {rollout.t[0]:g} s")
        ax.plot(x[-1], v[-1], "s", color="C3", ms=5, label=f"t = {rollout.t[-1]:g} s")
        ax.xaxis.set_major_locator(MaxNLocator(6))
        ax.set_xlabel(f"{xsym} [rad]")
        ax.set_ylabel(f"{vsym} [rad/s]")
        ax.set_title(f"payload {what}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle("Phase portraits of the payload's oscillation: direct start")
    return fig


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=120)
    return path
