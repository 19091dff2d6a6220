"""Videos of start-ups: each controller's rollout next to the direct start's, as GIF and MP4.

Frames are :func:`crane_env.render.render_frame` of the rollout's states, sampled at ``fps``,
one panel per controller with its name above it. The GIF needs only Pillow; the MP4 is written
where imageio and imageio-ffmpeg are installed (``pip install slewcrane[video]``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from crane_env.params import CraneParams
from crane_env.render import FRAME_SIZE, render_frame
from crane_env.simulate import Rollout

#: Defaults of :func:`write_videos` (and of ``evaluate.py --video-seconds/--video-fps/--video-scale``).
VIDEO_DEFAULTS = {"seconds": 15.0, "fps": 10.0, "scale": 0.5}
#: Height of the name strip above each panel [px, before scaling].
LABEL_HEIGHT = 20


def states_of(rollout: Rollout) -> np.ndarray:
    """The plant states ``(T, 9)`` of a single rollout (``alpha .. psi, alpha' .. psi', M``)."""
    cols = [
        rollout.alpha,
        rollout.beta,
        rollout.phi,
        rollout.psi,
        rollout.alpha_d,
        rollout.beta_d,
        rollout.phi_d,
        rollout.psi_d,
        rollout.M,
    ]
    return np.stack([np.asarray(c, dtype=np.float64) for c in cols], axis=-1)


def sample_times(rollout: Rollout, seconds: float, fps: float) -> np.ndarray:
    """Frame times ``0, 1/fps, ...`` up to ``seconds`` (at most the rollout's end)."""
    end = min(float(seconds), float(rollout.t[-1]))
    return np.arange(int(np.floor(end * fps + 1e-9)) + 1) / fps


def panel_frames(
    rollout: Rollout, params: CraneParams, target_speed: float, times: np.ndarray, label: str
) -> list[Image.Image]:
    """One labelled panel per time in ``times`` (the rollout's nearest recorded state at or after it)."""
    x = states_of(rollout)
    idx = np.minimum(np.searchsorted(rollout.t, times - 1e-9), len(rollout.t) - 1)
    out = []
    for i, t in zip(idx.tolist(), times.tolist(), strict=True):
        panel = Image.new("RGB", (FRAME_SIZE[0], FRAME_SIZE[1] + LABEL_HEIGHT), (255, 255, 255))
        ImageDraw.Draw(panel).text((8, 4), label, fill=(0, 0, 0))
        panel.paste(Image.fromarray(render_frame(x[i], params, target_speed, t)), (0, LABEL_HEIGHT))
        out.append(panel)
    return out


def side_by_side(panels: Sequence[Sequence[Image.Image]], scale: float = 1.0) -> list[Image.Image]:
    """Frames of the panel sequences put next to each other (the shorter ones hold their last
    frame), scaled by ``scale`` to even width and height (what H.264 needs)."""
    n = max(len(p) for p in panels)
    w, h = panels[0][0].size
    size = (2 * max(1, round(len(panels) * w * scale / 2)), 2 * max(1, round(h * scale / 2)))
    frames = []
    for k in range(n):
        frame = Image.new("RGB", (w * len(panels), h), (255, 255, 255))
        for j, seq in enumerate(panels):
            frame.paste(seq[min(k, len(seq) - 1)], (j * w, 0))
        frames.append(frame if frame.size == size else frame.resize(size, Image.Resampling.LANCZOS))
    return frames


def write_gif(frames: Sequence[Image.Image], path: Path, fps: float) -> Path:
    """An endlessly looping GIF at ``fps`` (Pillow; one shared 64-colour palette keeps it small)."""
    palette = frames[0].quantize(colors=64)
    images = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0, optimize=True
    )
    return path


def write_mp4(frames: Sequence[Image.Image], path: Path, fps: float) -> Path | None:
    """An H.264 MP4 at ``fps``; ``None`` (nothing written) where imageio-ffmpeg is not installed."""
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return None
    with imageio.get_writer(
        path, fps=fps, codec="libx264", macro_block_size=2, ffmpeg_log_level="error"
    ) as writer:
        for f in frames:
            writer.append_data(np.asarray(f))
    return path


def check_video_settings(settings: Mapping[str, float], prefix: str = "video ") -> None:
    """ValueError naming ``<prefix><key>`` for a setting (``seconds``, ``fps``, ``scale``) that is not a
    positive number."""
    for key, value in settings.items():
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise ValueError(f"{prefix}{key} must be a positive number, got {value!r}")


def write_videos(
    rollouts: Mapping[str, Rollout],
    params: CraneParams,
    out_dir: str | Path,
    *,
    reference: str | None = "direct",
    target_speed: float | None = None,
    seconds: float = VIDEO_DEFAULTS["seconds"],
    fps: float = VIDEO_DEFAULTS["fps"],
    scale: float = VIDEO_DEFAULTS["scale"],
) -> list[Path]:
    """``out_dir/video_<name>.gif`` (and ``.mp4`` where possible) per rollout, each next to the
    ``reference`` rollout (the direct start by default; alone for the reference itself).

    Raises:
        ValueError: naming ``seconds``, ``fps`` or ``scale`` when not positive, or ``reference``
            when it is not among ``rollouts``.
    """
    check_video_settings({"seconds": seconds, "fps": fps, "scale": scale})
    if reference is not None and reference not in rollouts:
        raise ValueError(f"video reference {reference!r} is not among the rollouts {sorted(rollouts)}")
    target = params.omega_star if target_speed is None else float(target_speed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    panels = {
        name: panel_frames(r, params, target, sample_times(r, seconds, fps), name)
        for name, r in rollouts.items()
    }
    paths: list[Path] = []
    for name in rollouts:
        seqs = [panels[name]] if reference in (None, name) else [panels[name], panels[reference]]
        frames = side_by_side(seqs, scale)
        paths.append(write_gif(frames, out_dir / f"video_{name}.gif", fps))
        mp4 = write_mp4(frames, out_dir / f"video_{name}.mp4", fps)
        if mp4 is not None:
            paths.append(mp4)
    return paths


def video_rollouts(
    controllers: Mapping[str, Any], params: CraneParams, horizon: float, **kwargs: Any
) -> dict[str, Rollout]:
    """The rollout of each controller (:func:`agents.evaluation.evaluate_controller`, same arguments)."""
    from agents.evaluation import evaluate_controller

    return {name: evaluate_controller(c, params, horizon, **kwargs)[0] for name, c in controllers.items()}
