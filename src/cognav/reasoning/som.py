"""Set-of-Mark rendering: translucent masks, contours and numbered marks on an RGB frame.

The paper queries its VLM with Set-of-Mark prompts: each segment of interest is tinted,
outlined and labelled with a number placed at its most interior pixel (the maximum of the
distance transform, so the mark sits inside the segment even for thin or concave shapes).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from cognav.core.types import BoolArray, ByteArray

__all__ = ["PALETTE", "mark_colour", "mark_position", "render_som"]

#: Mark colours (RGB): the i-th mask of a rendering gets ``PALETTE[i % len(PALETTE)]``.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (230, 25, 75),
    (60, 180, 75),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 240, 240),
    (240, 50, 230),
    (210, 245, 60),
    (250, 190, 190),
    (0, 128, 128),
    (170, 110, 40),
    (128, 0, 0),
)


def mark_colour(index: int) -> tuple[int, int, int]:
    """The RGB colour of the ``index``-th mask of a rendering (distinct for 12 masks)."""
    return PALETTE[int(index) % len(PALETTE)]


def mark_position(mask: BoolArray) -> tuple[int, int]:
    """``(row, col)`` of the most interior pixel of a non-empty ``(H, W)`` mask.

    The image border counts as outside, so a segment cut by the frame edge gets its mark
    inside the frame. Among pixels within half a pixel of the maximum depth, the one nearest
    their centroid wins (first in row-major order on a tie).
    """
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2 or not m.any():
        raise ValueError("mark_position needs a non-empty (H, W) mask")
    padded = np.pad(m, 1).astype(np.uint8)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 5)[1:-1, 1:-1]
    # Among the (near-)deepest pixels, the one closest to their centroid: a long band of
    # equal depth gets its mark in the middle, not at one end.
    rows, cols = np.nonzero(dist >= float(dist.max()) - 0.5)
    d2 = (rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2
    best = int(np.argmin(d2))
    return int(rows[best]), int(cols[best])


def render_som(
    rgb: ByteArray,
    masks: Sequence[tuple[int, BoolArray]],
    *,
    alpha: float = 0.45,
    contour_px: int | None = None,
) -> ByteArray:
    """The frame with each mask tinted, outlined and labelled with its number.

    Args:
        rgb: ``(H, W, 3)`` uint8 RGB frame (not modified).
        masks: ``(mark_id, mask)`` pairs; each mask is ``(H, W)`` bool; the i-th pair gets
            colour :func:`mark_colour` (i). Empty masks are skipped. Later masks are drawn
            over earlier ones; all labels are drawn last.
        alpha: tint opacity in [0, 1].
        contour_px: outline thickness in pixels (default: scaled with the image, >= 1).

    Returns:
        A new ``(H, W, 3)`` uint8 RGB image.
    """
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(
            f"render_som needs an (H, W, 3) uint8 RGB image, got {img.shape} {img.dtype}"
        )
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    h, w = img.shape[:2]
    scale = min(h, w) / 480.0
    thickness = contour_px if contour_px is not None else max(1, round(2 * scale))
    out = img.astype(np.float32)
    labels: list[tuple[int, tuple[int, int], tuple[int, int, int]]] = []
    outlines: list[tuple[BoolArray, tuple[int, int, int]]] = []
    for index, (mark_id, mask) in enumerate(masks):
        m = np.asarray(mask, dtype=bool)
        if m.shape != (h, w):
            raise ValueError(f"mask {mark_id} has shape {m.shape}, expected {(h, w)}")
        if not m.any():
            continue
        colour = mark_colour(index)
        out[m] = (1.0 - alpha) * out[m] + alpha * np.array(colour, dtype=np.float32)
        outlines.append((m, colour))
        labels.append((mark_id, mark_position(m), colour))
    result = np.clip(np.rint(out), 0, 255).astype(np.uint8)
    for m, colour in outlines:
        contours, _hier = cv2.findContours(
            m.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE
        )
        cv2.drawContours(result, contours, -1, colour, thickness, cv2.LINE_AA)
    for mark_id, (row, col), colour in labels:
        _draw_label(result, str(mark_id), row, col, colour, scale)
    return result


def _draw_label(
    img: ByteArray, text: str, row: int, col: int, colour: tuple[int, int, int], scale: float
) -> None:
    """A filled box in ``colour`` with ``text`` centred at (row, col), kept inside the image."""
    h, w = img.shape[:2]
    font = cv2.FONT_HERSHEY_SIMPLEX
    font_scale = max(0.35, 0.7 * scale)
    stroke = max(1, round(2 * scale))
    (tw, th), base = cv2.getTextSize(text, font, font_scale, stroke)
    pad = max(2, round(3 * scale))
    bw, bh = tw + 2 * pad, th + base + 2 * pad
    x0 = int(np.clip(col - bw // 2, 0, max(0, w - bw)))
    y0 = int(np.clip(row - bh // 2, 0, max(0, h - bh)))
    cv2.rectangle(img, (x0, y0), (x0 + bw - 1, y0 + bh - 1), colour, -1)
    cv2.rectangle(img, (x0, y0), (x0 + bw - 1, y0 + bh - 1), (0, 0, 0), 1)
    luminance = 0.299 * colour[0] + 0.587 * colour[1] + 0.114 * colour[2]
    ink = (0, 0, 0) if luminance > 150 else (255, 255, 255)
    cv2.putText(img, text, (x0 + pad, y0 + pad + th), font, font_scale, ink, stroke, cv2.LINE_AA)
