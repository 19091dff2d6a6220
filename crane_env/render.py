"""Rendering of the slewing crane: a top view with the sway drawn visibly, and bars (headless).

:func:`render_frame` draws an ``(H, W, 3)`` uint8 frame with Pillow (no display needed);
:class:`HumanViewer` shows frames in a matplotlib window where a display is (and does nothing
on a headless machine or a non-interactive backend).
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from . import dynamics as dyn
from .metrics import OFFSET_TOL, SPEED_TOL
from .params import CraneParams

#: Frame size (width, height) [px].
FRAME_SIZE = (600, 400)
#: Offsets of gripper and payload are drawn this many times larger than they are.
SWAY_EXAGGERATION = 10.0
_VIEW = 400  # the top view's square panel [px]
_R_JIB = 150.0  # the jib head's radius in the top view [px]
_BG, _FG, _GRID = (255, 255, 255), (30, 30, 30), (215, 215, 215)
_JIB, _GRIPPER, _PAYLOAD, _BAND = (90, 90, 100), (40, 90, 200), (230, 120, 20), (60, 170, 80)
_FONT = ImageFont.load_default()
_NON_INTERACTIVE = {"agg", "pdf", "ps", "svg", "pgf", "cairo", "template"}


def episode_frame(x: np.ndarray, maps, time: float, task, theta: float) -> np.ndarray:
    """:func:`render_frame` of an env's episode: state ``x`` of the plant and reference speed of ``maps``
    (:class:`~crane_env.core.maps.TaskMaps`), the task's final speed and, if it has one, its target."""
    target = theta if task.target_position else None
    return render_frame(x, maps.params, maps.target_speed, time, task.final_speed, target)


def render_frame(
    x: np.ndarray,
    params: CraneParams,
    target_speed: float,
    time: float = 0.0,
    final_speed: float = 1.0,
    target_angle: float | None = None,
) -> np.ndarray:
    """One frame of state ``x`` (9 entries): top view of jib, gripper and payload, and bars.

    Top view: the jib rotates with ``beta``; gripper and payload are drawn at the jib head's
    radius, lagging it by their offsets ``d_g``, ``d_p`` exaggerated :data:`SWAY_EXAGGERATION`
    times (the green arc is the +-5 cm band, exaggerated alike); ``target_angle`` [rad] (the
    move's) is marked on the circle. Bars: crane and motor speed over the task's reference speed
    ``target_speed``, marked at the speed the task ends at (``final_speed``: 1 for the start-up, 0
    for the stop and the move; the band is green), drive torque ``M`` and elastic torque ``Mc``
    over ``M_max``.

    Returns:
        ``(400, 600, 3)`` uint8 RGB array.
    """
    x = np.asarray(x, dtype=np.float64)
    if not np.isfinite(x).all():  # a blown-up state (the env terminates): say so rather than draw it
        img = Image.new("RGB", FRAME_SIZE, _BG)
        ImageDraw.Draw(img).multiline_text(
            (8, 8), f"t = {time:6.2f} s\nstate not finite", fill=_FG, font=_FONT
        )
        return np.asarray(img, dtype=np.uint8).copy()
    q, qd = x[dyn.Q], x[dyn.QD]
    d_g, d_p = (float(v) for v in dyn.offsets(q, params))
    Mc = float(dyn.elastic_torque(q, qd, params))
    img = Image.new("RGB", FRAME_SIZE, _BG)
    draw = ImageDraw.Draw(img)
    _top_view(draw, float(q[1]), d_g, d_p, params)
    if target_angle is not None:
        c = _VIEW / 2.0
        ends = [
            (c + r * math.cos(target_angle), c - r * math.sin(target_angle))
            for r in (_R_JIB - 12, _R_JIB + 12)
        ]
        draw.line(ends, fill=_BAND, width=3)
    speed, motor = float(qd[1]) / target_speed, float(qd[0]) / target_speed
    bars = (
        ("crane", speed, 0.0, 1.25, final_speed, SPEED_TOL),
        ("motor", motor, 0.0, 1.25, final_speed, SPEED_TOL),
        ("M", float(x[dyn.I_M]) / params.M_max, -1.0, 1.0, None, 0.0),
        ("Mc", Mc / params.M_max, -2.0, 2.0, params.M0 / params.M_max, 0.0),
    )
    for i, bar in enumerate(bars):
        _bar(draw, _VIEW + 22 + 45 * i, *bar)
    text = f"t = {time:6.2f} s\nd_g = {d_g:+.3f} m\nd_p = {d_p:+.3f} m\nspeed = {100 * speed:5.1f} %"
    draw.multiline_text((8, 8), text, fill=_FG, font=_FONT)
    draw.text((8, _VIEW - 18), f"top view, sway x{SWAY_EXAGGERATION:g}", fill=_FG, font=_FONT)
    return np.asarray(img, dtype=np.uint8).copy()


def _top_view(draw: ImageDraw.ImageDraw, beta: float, d_g: float, d_p: float, p: CraneParams) -> None:
    c = _VIEW / 2.0
    scale = _R_JIB / p.rho  # px per m
    draw.ellipse([c - _R_JIB, c - _R_JIB, c + _R_JIB, c + _R_JIB], outline=_GRID)

    def at(angle: float, radius: float = _R_JIB) -> tuple[float, float]:
        return c + radius * math.cos(angle), c - radius * math.sin(angle)

    # the usable band around the jib head: +-5 cm, exaggerated
    half = SWAY_EXAGGERATION * OFFSET_TOL / p.rho
    deg = (math.degrees(beta - half), math.degrees(beta + half))
    box = [c - _R_JIB - 4, c - _R_JIB - 4, c + _R_JIB + 4, c + _R_JIB + 4]
    draw.arc(box, -deg[1], -deg[0], fill=_BAND, width=5)
    draw.line([at(beta + math.pi, 0.3 * _R_JIB), at(beta)], fill=_JIB, width=7)  # counter-jib and jib
    draw.ellipse([c - 10, c - 10, c + 10, c + 10], fill=_JIB)  # slewing axis
    head = at(beta)
    # offsets d = rho * (beta - angle): the gripper/payload lag the jib head by d (exaggerated)
    grip = at(beta - SWAY_EXAGGERATION * d_g / p.rho)
    pay = at(beta - SWAY_EXAGGERATION * d_p / p.rho)
    draw.line([head, grip], fill=_GRIPPER, width=2)
    draw.line([grip, pay], fill=_PAYLOAD, width=2)
    for (px, py), r, col in ((grip, 6, _GRIPPER), (pay, 9, _PAYLOAD)):
        draw.ellipse([px - r, py - r, px + r, py + r], fill=col, outline=_FG)
    draw.ellipse([head[0] - 3, head[1] - 3, head[0] + 3, head[1] + 3], fill=_FG)
    draw.line([(8, _VIEW - 26), (8 + 5 * scale, _VIEW - 26)], fill=_FG, width=2)  # 5 m scale bar
    draw.text((12 + 5 * scale, _VIEW - 32), "5 m", fill=_FG, font=_FONT)


def _bar(
    draw, x0: float, label: str, value: float, lo: float, hi: float, mark: float | None, band: float
) -> None:
    """A vertical bar from 0 to ``value`` on the axis ``[lo, hi]``, with an optional mark (and a band of
    half-width ``band`` around it, in the value's units)."""
    top, bottom, width = 30.0, _VIEW - 40.0, 26.0

    def ypos(v: float) -> float:
        v = min(max(v, lo), hi)
        return bottom - (v - lo) / (hi - lo) * (bottom - top)

    draw.rectangle([x0, top, x0 + width, bottom], outline=_GRID)
    y_zero, y_val = ypos(0.0), ypos(value)
    colour = _BAND if (mark is not None and band > 0 and abs(value - mark) <= band) else _GRIPPER
    draw.rectangle([x0 + 3, min(y_zero, y_val), x0 + width - 3, max(y_zero, y_val)], fill=colour)
    if mark is not None:
        if band > 0:
            draw.rectangle([x0 - 3, ypos(mark + band), x0 + width + 3, ypos(mark - band)], outline=_BAND)
        draw.line([(x0 - 5, ypos(mark)), (x0 + width + 5, ypos(mark))], fill=_FG, width=1)
    draw.line([(x0 - 2, y_zero), (x0 + width + 2, y_zero)], fill=_FG)
    draw.text((x0, bottom + 6), label, fill=_FG, font=_FONT)
    draw.text((x0 - 4, bottom + 20), f"{value:+.2f}", fill=_FG, font=_FONT)


class HumanViewer:
    """A matplotlib window that shows frames at ``fps``; inert without a display."""

    def __init__(self, fps: float) -> None:
        self.fps = float(fps)
        self._fig = None
        self._image = None
        self.enabled: bool | None = None

    def show(self, frame: np.ndarray) -> None:
        """Draw ``frame``; the first call opens the window (if the backend is interactive)."""
        if self.enabled is None:
            import matplotlib

            self.enabled = matplotlib.get_backend().lower() not in _NON_INTERACTIVE
        if not self.enabled:
            return
        import matplotlib.pyplot as plt

        if self._fig is None:
            plt.ion()
            self._fig, ax = plt.subplots(figsize=(FRAME_SIZE[0] / 100, FRAME_SIZE[1] / 100))
            self._image = ax.imshow(frame)
            ax.set_axis_off()
            self._fig.canvas.manager.set_window_title("SlewCrane")
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._fig.canvas.draw_idle()
        plt.pause(1.0 / self.fps)

    def close(self) -> None:
        """Close the window."""
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
