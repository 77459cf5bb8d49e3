"""Episode videos (GIF, or MP4 with the optional ``imageio-ffmpeg`` package).

:func:`episode_video` turns an episode folder of a results folder
(``DIR/episodes/<variant>/<episode_id>/`` with ``frames/NNN.jpg`` and/or ``maps/NNN.png``,
NNN = step) into an animation: at every step that has a first-person frame, the frame and
the latest cognitive map at or before that step side by side, under a caption line with
the step, the cognitive state (from ``trace.json``) and the target.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import imageio.v3 as iio
import numpy as np
from numpy.typing import NDArray

from cognav.core.errors import CognavError, InputFileError
from cognav.report.plots import read_trace, step_images
from cognav.report.tables import EPISODES_DIR, STATE_NAMES

VIDEO_SUFFIXES = (".gif", ".mp4")
_CAPTION_PX = 26

Image = NDArray[np.uint8]


def _read_rgb(path: Path) -> Image:
    try:
        img = np.asarray(iio.imread(path))
    except Exception as e:  # imageio raises many kinds for a corrupt file
        raise InputFileError(path, f"not a readable image ({e})") from None
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, :3]).astype(np.uint8)


def _fit_height(img: Image, height: int) -> Image:
    h, w = img.shape[:2]
    width = max(1, round(w * height / h))
    return np.asarray(cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA), np.uint8)


def _caption(text: str, width: int) -> Image:
    bar = np.full((_CAPTION_PX, width, 3), 32, dtype=np.uint8)
    cv2.putText(bar, text, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (240, 240, 240), 1, cv2.LINE_AA)
    return bar


def _latest(items: Sequence[tuple[int, Path]], step: int) -> Path | None:
    best: Path | None = None
    for s, p in items:
        if s <= step:
            best = p
        else:
            break
    return best if best is not None else (items[0][1] if items else None)


def find_episode_dir(root: str | Path, episode: str | None, variant: str | None = None) -> Path:
    """The folder of ``episode`` in a results folder (``root/episodes/<variant>/<id>``), or
    ``root`` itself when it is an episode folder (has ``frames/``, ``maps/`` or
    ``trace.json``) and ``episode`` is None.

    Raises:
        CognavError: no such folder or episode, or the episode is in several variants and
            ``variant`` is None (the message lists them).
    """
    root = Path(root)
    if not root.is_dir():
        raise InputFileError(root, "no such folder")
    if episode is None:
        if any((root / n).exists() for n in ("frames", "maps", "trace.json")):
            return root
        raise CognavError(f"{root}: not an episode folder; name the episode with --episode ID")
    base = root / EPISODES_DIR
    variants = sorted(p.name for p in base.iterdir() if p.is_dir()) if base.is_dir() else []
    if variant is not None:
        if variant not in variants:
            raise CognavError(
                f"{base}: no variant {variant!r}; available: {', '.join(variants) or 'none'}"
            )
        variants = [variant]
    hits = [v for v in variants if (base / v / episode).is_dir()]
    if not hits:
        raise CognavError(
            f"{base}: no saved episode {episode!r}"
            + (f" in variant {variant!r}" if variant else "")
            + " (run the suite with save_traces/save_frames: true)"
        )
    if len(hits) > 1:
        raise CognavError(
            f"episode {episode!r} is saved for several variants ({', '.join(hits)}); "
            "pick one with --variant"
        )
    return base / hits[0] / episode


def compose_frames(episode_dir: str | Path, height: int = 240, every: int = 1) -> list[Image]:
    """The video frames of an episode folder, each (H, W, 3) uint8 of one size.

    Args:
        episode_dir: a folder with ``frames/NNN.*`` and/or ``maps/NNN.*`` (and optionally
            ``trace.json`` for the states and target).
        height: pixel height of the picture row (the caption bar adds 26 px).
        every: keep every ``every``-th time step.

    Raises:
        InputFileError: the folder does not exist, has no frames or maps, or an image is
            unreadable.
    """
    d = Path(episode_dir)
    if not d.is_dir():
        raise InputFileError(d, "no such episode folder")
    frames, maps = step_images(d / "frames"), step_images(d / "maps")
    if not frames and not maps:
        raise InputFileError(d, "no frames/ or maps/ images (run the suite with save_frames: true)")
    trace: dict[str, Any] = read_trace(d) or {}
    states = [str(s) for s in trace.get("states") or []]
    target = str(trace.get("target") or (trace.get("record") or {}).get("object_category") or "")
    timeline = [s for s, _ in (frames or maps)][:: max(1, every)]
    # fixed panel widths from the first images, so that every video frame has one size
    widths = []
    if frames:
        widths.append(_fit_height(_read_rgb(frames[0][1]), height).shape[1])
    if maps:
        widths.append(_fit_height(_read_rgb(maps[0][1]), height).shape[1])
    out: list[Image] = []
    cache: dict[Path, Image] = {}
    for step in timeline:
        panels = []
        for items, w in zip([x for x in (frames, maps) if x], widths, strict=True):
            src = _latest(items, step)
            assert src is not None
            if src not in cache:
                img = _read_rgb(src)
                cache.clear()  # keep only the latest map in memory
                cache[src] = np.asarray(
                    cv2.resize(img, (w, height), interpolation=cv2.INTER_AREA), np.uint8
                )
            panels.append(cache[src])
        row = np.hstack(panels) if len(panels) > 1 else panels[0]
        state = states[min(step, len(states) - 1)] if states else ""
        text = f"step {step}"
        if state:
            text += f"  {state} {STATE_NAMES.get(state, '')}"
        if target:
            text += f"  target: {target}"
        out.append(np.vstack([_caption(text, row.shape[1]), row]))
    return out


def episode_video(
    episode_dir: str | Path, out: str | Path, fps: float = 8.0, height: int = 240, every: int = 1
) -> Path:
    """Write the video of an episode folder (see :func:`compose_frames`) to ``out``.

    The format follows the suffix: ``.gif`` (default choice, needs nothing extra) or
    ``.mp4`` (H.264 through imageio's FFMPEG plugin, which needs ``pip install
    imageio-ffmpeg``).

    Raises:
        CognavError: an unknown suffix, a bad ``fps``, or MP4 without imageio-ffmpeg.
        InputFileError: see :func:`compose_frames`.
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise CognavError(f"{out}: unknown video format {suffix or '(none)'!r}; use .gif or .mp4")
    if not fps > 0:
        raise CognavError(f"fps: must be > 0, got {fps}")
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise CognavError(
            f"{out}: MP4 needs the imageio-ffmpeg package (pip install imageio-ffmpeg); "
            "or write a .gif"
        )
    frames = compose_frames(episode_dir, height=height, every=every)
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        iio.imwrite(out, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
        return out
    h, w = frames[0].shape[:2]
    ph, pw = (-h) % 16, (-w) % 16  # H.264 wants multiples of 16
    padded = [np.pad(f, ((0, ph), (0, pw), (0, 0)), mode="edge") for f in frames]
    import imageio.v2 as iio2

    writer = iio2.get_writer(
        out, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=7, macro_block_size=16
    )
    try:
        for f in padded:
            writer.append_data(f)
    finally:
        writer.close()
    return out
