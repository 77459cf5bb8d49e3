"""The simulated detector: the simulator's instance buffer seen through a calibrated noise model.

:class:`SimDetector` stands in for an open-vocabulary segmenter (Grounded-SAM and the like).
It reads the privileged ``observation.instance_ids`` buffer (int32 (H, W), 0 = no object,
``k > 0`` = the scene's instance ``k``) and, per frame, with a random stream seeded by
``(episode seed, observation.step)``:

1. **misses**: every visible instance with pixel area ``A`` and median valid depth ``d`` (m)
   is detected with probability
   ``p = p_max * (1 - exp(-A' / area_scale_px)) * exp(-max(0, d - near_range_m) / range_decay_m)``
   where ``A' = A * reference_pixels / (H * W)`` is the area rescaled to a 640x480 image.
   Big objects close by are nearly always found; small ones at 4-5 m are often missed.
2. **confusions**: a detected instance of category ``c`` gets label ``c'`` with probability
   ``confusions[c][c'] * (1 + confusion_hardness_gain * h)``, ``h = 1 - p / p_max`` (harder
   views, i.e. small or far, are confused more), the row rescaled to at most 1.
3. **false positives**: with probability ``false_positive_rate`` per frame, one hallucinated
   detection with a label from ``false_positive_categories`` (the goal categories by
   default) on an elliptic blob of structure pixels (walls, floor) or of another object.
4. **masks**: the instance's pixels eroded (``cv2.erode``, elliptic kernel of radius 1-3 px
   growing with the area); masks smaller than ``min_area_px`` after erosion are dropped.
5. **scores**: ``base + gain * q + noise`` with ``q = p / p_max``, higher for correct labels than
   for confusions; false positives draw from a lower distribution. The distributions overlap,
   so no score threshold separates right from wrong perfectly.

:class:`DetectionEvaluator` measures per-category, per-frame precision and recall of any
detector against the instance buffer (``benchmarks/bench_detector.py`` uses it to calibrate
the defaults; the figures are in ``docs/perception.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Annotated, ClassVar

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import AfterValidator, Field, field_validator
from scipy import ndimage

from cognav.core.config import Config, FieldProblem, key_path
from cognav.core.errors import CognavError, UnknownCategoryError
from cognav.core.types import BoolArray, Detection, FloatArray, IntArray, Observation
from cognav.perception.base import InstanceTruth
from cognav.scenes.categories import GOAL_CATEGORIES, canonical_category

#: Image area (pixels) that the pixel quantities of :class:`SimDetectorConfig` refer to.
REFERENCE_PIXELS = 640 * 480

#: Default category confusions: true category -> {reported category: probability per
#: detection} for an easy view (``h = 0``); look-alikes in both directions.
DEFAULT_CONFUSIONS: Mapping[str, Mapping[str, float]] = {
    "sofa": {"bed": 0.05, "chair": 0.05},
    "bed": {"sofa": 0.04},
    "chair": {"sofa": 0.01, "stool": 0.02},
    "stool": {"chair": 0.15},
    "plant": {"vase": 0.05},
    "vase": {"plant": 0.10},
    "lamp": {"plant": 0.03},
    "tv_monitor": {"picture": 0.05, "laptop": 0.02},
    "picture": {"tv_monitor": 0.06, "mirror": 0.02},
    "mirror": {"tv_monitor": 0.05, "picture": 0.05},
    "laptop": {"tv_monitor": 0.08},
    "toilet": {"sink": 0.05},
    "sink": {"toilet": 0.025},
    "bathtub": {"toilet": 0.01},
    "nightstand": {"cabinet": 0.06},
    "dresser": {"cabinet": 0.08},
    "cabinet": {"dresser": 0.05},
    "desk": {"table": 0.08},
    "dining_table": {"table": 0.08},
    "table": {"desk": 0.05, "dining_table": 0.05},
    "bookshelf": {"shelf": 0.08},
    "shelf": {"bookshelf": 0.06},
    "tv_stand": {"cabinet": 0.06},
}


def _default_confusions() -> dict[str, dict[str, float]]:
    return {k: dict(v) for k, v in DEFAULT_CONFUSIONS.items()}


def _canonical(name: str) -> str:
    """``name`` if it is a canonical category name (else ValueError naming the right one)."""
    try:
        canon = canonical_category(name)
    except UnknownCategoryError as exc:
        raise ValueError(str(exc)) from None
    if canon != name:
        raise ValueError(f"{name!r} is not a canonical category name (use {canon!r})")
    return name


#: A canonical category name (:func:`~cognav.scenes.categories.canonical_category`).
_Category = Annotated[str, AfterValidator(_canonical)]
#: A probability in [0, 1].
_Probability = Annotated[float, Field(ge=0, le=1)]


class SimDetectorConfig(Config):
    """Parameters of :class:`SimDetector`'s noise model; the defaults are the calibrated ones
    documented in ``docs/perception.md``. Pixel quantities (``*_px``) refer to a 640x480
    image and scale with the image area (radii with its square root).

    Category names (keys and values of ``confusions``, ``false_positive_categories``) must be
    canonical; each ``confusions`` row sums to at most 1 and never names its own category.

    Raises:
        ConfigError: naming the field (``detector.<field>``), for a bad value or key.
    """

    _section: ClassVar[str] = "detector"

    #: Detection probability of a large, near object.
    p_max: float = Field(default=0.97, gt=0, le=1)
    #: Area (px) at which the area factor ``1 - exp(-A / area_scale_px)`` reaches 63 %.
    area_scale_px: float = Field(default=1500.0, gt=0)
    #: Range (m, median depth) up to which distance does not lower the detection probability.
    near_range_m: float = Field(default=2.5, ge=0)
    #: Beyond ``near_range_m`` the probability decays as ``exp(-(d - near) / range_decay_m)``.
    range_decay_m: float = Field(default=3.5, gt=0)
    #: Instances (before erosion) and masks (after erosion) smaller than this are dropped (px).
    min_area_px: float = Field(default=60.0, gt=0)
    #: True category -> {reported category: probability} for an easy view.
    confusions: Mapping[_Category, Mapping[_Category, _Probability]] = Field(
        default_factory=_default_confusions
    )
    #: Confusion probabilities are multiplied by ``1 + gain * h``, ``h = 1 - p / p_max``.
    confusion_hardness_gain: float = Field(default=2.0, ge=0)
    #: Probability per frame of one hallucinated detection.
    false_positive_rate: float = Field(default=0.05, ge=0, le=1)
    #: Labels that hallucinations take (uniformly).
    false_positive_categories: tuple[_Category, ...] = GOAL_CATEGORIES
    #: Fraction of hallucinations placed on another object (the rest on walls/floor).
    false_positive_on_object: float = Field(default=0.5, ge=0, le=1)
    #: Semi-axes (px) of the hallucinated blob, drawn uniformly in this range.
    false_positive_radius_px: tuple[float, float] = (15.0, 60.0)
    #: Erosion radius 1 px below the first area (px), 2 px below the second, 3 px above.
    erosion_area_px: tuple[float, float] = (2500.0, 25000.0)
    #: Score of a correct label: ``base + gain * q + N(0, score_noise)``, ``q = p / p_max``.
    score_true_base: float = 0.40
    score_true_gain: float = 0.45
    #: Score of a confused label: ``base + gain * q + N(0, score_noise)``.
    score_confused_base: float = 0.35
    score_confused_gain: float = 0.40
    score_noise: float = Field(default=0.12, ge=0)
    #: Score of a hallucination: ``N(mean, sd)``.
    score_false_positive_mean: float = 0.48
    score_false_positive_sd: float = Field(default=0.12, ge=0)

    @field_validator("confusions")
    @classmethod
    def _rows(cls, value: Mapping[str, Mapping[str, float]]) -> Mapping[str, Mapping[str, float]]:
        for src, row in value.items():
            if src in row:
                raise FieldProblem(
                    key_path(src), f"a category cannot be confused with itself ({src!r})"
                )
            total = sum(row.values())
            if total > 1.0 + 1e-9:
                raise FieldProblem(key_path(src), f"probabilities sum to {total:.3f} > 1")
        return value

    @field_validator("false_positive_categories")
    @classmethod
    def _not_empty(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if not value:
            raise ValueError("must not be empty")
        return value

    @field_validator("false_positive_radius_px")
    @classmethod
    def _radius_range(cls, value: tuple[float, float]) -> tuple[float, float]:
        lo, hi = value
        if not 0.0 < lo <= hi:
            raise ValueError(f"need 0 < min <= max, got {value}")
        return value

    @field_validator("erosion_area_px")
    @classmethod
    def _erosion_range(cls, value: tuple[float, float]) -> tuple[float, float]:
        e1, e2 = value
        if not 0.0 <= e1 <= e2:
            raise ValueError(f"need 0 <= first <= second, got {value}")
        return value

    def detection_probability(self, area_px: float, distance_m: float) -> float:
        """Probability that an instance covering ``area_px`` pixels (640x480 equivalent) at
        median depth ``distance_m`` metres is detected."""
        area = 1.0 - math.exp(-max(area_px, 0.0) / self.area_scale_px)
        rng = math.exp(-max(0.0, distance_m - self.near_range_m) / self.range_decay_m)
        return self.p_max * area * rng

    def erosion_radius(self, area_px: float) -> int:
        """Erosion radius in pixels (at 640x480) for an instance of ``area_px`` pixels."""
        e1, e2 = self.erosion_area_px
        return 1 if area_px < e1 else (2 if area_px < e2 else 3)


# ------------------------------------------------------------------------ instance regions


@dataclass(frozen=True)
class _Region:
    """One instance's pixels in a frame: ``labels[box] == label`` (``labels`` is the frame's
    relabelled buffer), ``area`` in pixels, ``depth`` the median valid depth (m, or nan)."""

    instance_id: int
    label: int
    box: tuple[slice, slice]
    area: int
    depth: float


#: Instance ids up to this value are used directly as ``find_objects`` labels.
_MAX_DIRECT_ID = 1 << 16


def _regions(ids: IntArray, depth: FloatArray) -> tuple[IntArray, list[_Region]]:
    """The frame's instance regions (ids > 0), ordered by instance id, and the label buffer
    they refer to (int32 (H, W), 0 where there is no instance)."""
    positive = ids > 0
    if not positive.any():
        return np.zeros(ids.shape, dtype=np.int32), []
    lut: npt.NDArray[np.int64] | None = None
    if int(ids.max()) <= _MAX_DIRECT_ID:
        labels = ids if int(ids.min()) >= 0 else np.where(positive, ids, 0)
        labels = np.ascontiguousarray(labels, dtype=np.int32)
    else:
        uniq, inverse = np.unique(ids[positive], return_inverse=True)
        labels = np.zeros(ids.shape, dtype=np.int32)
        labels[positive] = (inverse + 1).astype(np.int32)
        lut = uniq.astype(np.int64)
    out: list[_Region] = []
    for j, box in enumerate(ndimage.find_objects(labels)):
        if box is None:
            continue
        label = j + 1
        sub = labels[box] == label
        area = int(np.count_nonzero(sub))
        d = depth[box][sub]
        d = d[d > 0.0]
        med = float(np.median(d)) if d.size else math.nan
        inst = int(lut[j]) if lut is not None else label
        out.append(_Region(inst, label, (box[0], box[1]), area, med))
    return labels, out


def _check_buffers(
    observation: Observation, who: str, ids: IntArray | None = None
) -> tuple[IntArray, FloatArray]:
    if ids is None:
        ids = observation.instance_ids
    if ids is None:
        raise CognavError(
            f"{who}: no instance buffer for this frame; the simulated detector needs the "
            "world's ground truth (use a real detector for observations without it)"
        )
    ids = np.asarray(ids)
    depth = np.asarray(observation.depth, dtype=np.float32)
    if ids.ndim != 2 or not np.issubdtype(ids.dtype, np.integer):
        raise CognavError(
            f"{who}: observation.instance_ids must be an integer (H, W) array, "
            f"got {ids.dtype} {ids.shape}"
        )
    if depth.shape != ids.shape:
        raise CognavError(
            f"{who}: observation.depth {depth.shape} and instance_ids {ids.shape} differ in shape"
        )
    return ids, depth


def _clip01(v: float) -> float:
    return float(min(0.99, max(0.01, v)))


# ------------------------------------------------------------------------------- detector


class SimDetector:
    """The embedded :class:`~cognav.perception.base.Detector` (see the module docstring).

    Args:
        categories: the simulator's instance id -> category name (the evaluation harness
            builds it from ``scene.instances``; the agent never sees the scene). Aliases
            are canonicalised. Ids in the buffer that are not in the mapping are ignored.
        config: the noise model.
        seed: the initial episode seed; :meth:`reset` replaces it.
        frames: where each frame's int32 (H, W) instance buffer comes from (the world's
            :meth:`~cognav.perception.base.InstanceTruth.instance_ids`); None: from
            ``observation.instance_ids`` (hand-made observations in tests and benchmarks).
            :meth:`from_truth` builds the detector of a world.

    Raises:
        CognavError: for a non-positive id or an unknown category name.
    """

    def __init__(
        self,
        categories: Mapping[int, str],
        config: SimDetectorConfig | None = None,
        seed: int = 0,
        frames: Callable[[], IntArray | None] | None = None,
    ) -> None:
        self.config = config or SimDetectorConfig()
        self._frames = frames
        self.categories: dict[int, str] = {}
        for key, name in categories.items():
            if isinstance(key, bool) or not isinstance(key, int | np.integer) or key <= 0:
                raise CognavError(f"SimDetector.categories: instance id {key!r} is not an int > 0")
            try:
                self.categories[int(key)] = canonical_category(name)
            except UnknownCategoryError as exc:
                raise CognavError(f"SimDetector.categories[{key}]: {exc}") from None
        self._seed = int(seed)
        self._rows: dict[str, tuple[tuple[str, ...], npt.NDArray[np.float64]]] = {}
        for src, row in self.config.confusions.items():
            if row:
                names = tuple(row)
                self._rows[src] = (names, np.cumsum([row[n] for n in names], dtype=np.float64))

    @classmethod
    def from_truth(
        cls, truth: InstanceTruth, config: SimDetectorConfig | None = None, seed: int = 0
    ) -> SimDetector:
        """The detector of a world: its categories and, every frame, its instance buffer
        (the observations an environment hands agents carry none)."""
        return cls(truth.instance_categories(), config, seed, frames=truth.instance_ids)

    @property
    def seed(self) -> int:
        """The current episode seed."""
        return self._seed

    def reset(self, seed: int) -> None:
        """Start an episode: detections are a function of ``(seed, step, buffers)`` only."""
        self._seed = int(seed)

    def _rng(self, step: int) -> np.random.Generator:
        seq = np.random.SeedSequence([self._seed % (1 << 64), int(step) % (1 << 64), 0x5D37EC7])
        return np.random.default_rng(seq)

    def detect(self, observation: Observation) -> list[Detection]:
        """Detections in one frame, highest score first; masks are bool (H, W).

        Raises:
            CognavError: if ``observation.instance_ids`` is missing or its shape does not
            match the depth image.
        """
        frame_ids = self._frames() if self._frames is not None else None
        ids, depth = _check_buffers(observation, "SimDetector", frame_ids)
        cfg = self.config
        h, w = ids.shape
        scale = (h * w) / REFERENCE_PIXELS
        min_area = max(1.0, cfg.min_area_px * scale)
        labels, regions = _regions(ids, depth)
        max_range = float(observation.camera.max_depth)
        rng = self._rng(observation.step)
        uniforms = rng.random((len(regions), 2))
        normals = rng.standard_normal(len(regions))
        fp_draws = rng.random(7)
        fp_noise = float(rng.standard_normal())

        out: list[Detection] = []
        visible: list[_Region] = []
        for reg, (u_det, u_conf), z in zip(regions, uniforms, normals, strict=True):
            if reg.area < min_area:
                continue
            visible.append(reg)
            true_cat = self.categories.get(reg.instance_id)
            if true_cat is None:
                continue
            area_ref = reg.area / scale
            dist = reg.depth if math.isfinite(reg.depth) else max_range
            p = cfg.detection_probability(area_ref, dist)
            if u_det >= p:
                continue
            q = p / cfg.p_max
            label, confused = self._label(true_cat, float(u_conf), 1.0 - q)
            mask = self._eroded_mask(labels, reg, area_ref, scale)
            if np.count_nonzero(mask) < min_area:
                continue
            if confused:
                score = cfg.score_confused_base + cfg.score_confused_gain * q
            else:
                score = cfg.score_true_base + cfg.score_true_gain * q
            out.append(Detection(mask, label, _clip01(score + cfg.score_noise * float(z))))

        fp = self._false_positive(ids, depth, labels, visible, fp_draws, fp_noise, scale, min_area)
        if fp is not None:
            out.append(fp)
        out.sort(key=lambda d: -d.score)
        return out

    def _label(self, true_cat: str, u: float, hardness: float) -> tuple[str, bool]:
        """The reported label for one detection (``u`` uniform in [0, 1))."""
        row = self._rows.get(true_cat)
        if row is None:
            return true_cat, False
        names, cum = row
        total = float(cum[-1])
        p_conf = min(1.0, total * (1.0 + self.config.confusion_hardness_gain * hardness))
        if total <= 0.0 or u >= p_conf:
            return true_cat, False
        k = int(np.searchsorted(cum, u / p_conf * total, side="right"))
        return names[min(k, len(names) - 1)], True

    def _eroded_mask(
        self, labels: IntArray, reg: _Region, area_ref: float, scale: float
    ) -> BoolArray:
        """The instance's pixels eroded by a radius growing with its area, as (H, W) bool."""
        h, w = labels.shape
        r = max(1, round(self.config.erosion_radius(area_ref) * math.sqrt(scale)))
        rs, cs = reg.box
        r0, r1 = max(0, rs.start - r), min(h, rs.stop + r)
        c0, c1 = max(0, cs.start - r), min(w, cs.stop + r)
        sub = (labels[r0:r1, c0:c1] == reg.label).astype(np.uint8)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        eroded = cv2.erode(sub, kernel)
        mask = np.zeros((h, w), dtype=np.bool_)
        mask[r0:r1, c0:c1] = eroded.astype(np.bool_)
        return mask

    def _false_positive(
        self,
        ids: IntArray,
        depth: FloatArray,
        labels: IntArray,
        visible: Sequence[_Region],
        u: npt.NDArray[np.float64],
        z: float,
        scale: float,
        min_area: float,
    ) -> Detection | None:
        """At most one hallucinated detection (``u``: 7 uniforms, ``z`` a standard normal drawn
        for this frame, whether or not a hallucination happens)."""
        cfg = self.config
        if u[0] >= cfg.false_positive_rate:
            return None
        valid = depth > 0.0
        on_object = u[1] < cfg.false_positive_on_object and bool(visible)
        true_cat: str | None = None
        if on_object:
            reg = visible[min(int(u[2] * len(visible)), len(visible) - 1)]
            region = (labels == reg.label) & valid
            true_cat = self.categories.get(reg.instance_id)
        else:
            region = (ids <= 0) & valid
        pixels = np.flatnonzero(region)
        if pixels.size == 0:
            return None
        h, w = ids.shape
        seed_px = int(pixels[min(int(u[3] * pixels.size), pixels.size - 1)])
        vr, vc = divmod(seed_px, w)
        lo, hi = cfg.false_positive_radius_px
        ra = max(1.0, (lo + (hi - lo) * float(u[4])) * math.sqrt(scale))
        rb = max(1.0, (lo + (hi - lo) * float(u[5])) * math.sqrt(scale))
        r0, r1 = max(0, int(vr - rb)), min(h, int(vr + rb) + 1)
        c0, c1 = max(0, int(vc - ra)), min(w, int(vc + ra) + 1)
        yy, xx = np.ogrid[r0:r1, c0:c1]
        blob = ((yy - vr) / rb) ** 2 + ((xx - vc) / ra) ** 2 <= 1.0
        mask = np.zeros((h, w), dtype=np.bool_)
        mask[r0:r1, c0:c1] = blob & region[r0:r1, c0:c1]
        if np.count_nonzero(mask) < min_area:
            return None
        choices = [c for c in cfg.false_positive_categories if c != true_cat]
        if not choices:
            return None
        label = choices[min(int(u[6] * len(choices)), len(choices) - 1)]
        score = cfg.score_false_positive_mean + cfg.score_false_positive_sd * z
        return Detection(mask, label, _clip01(score))


# ----------------------------------------------------------------------------- evaluation


@dataclass
class CategoryCounts:
    """Per-frame detection counts for one category, accumulated over frames.

    ``detections``: detections labelled with the category; ``correct``: those whose mask
    lies mostly on an instance of it; ``confused``: mostly on an instance of another
    category; ``hallucinated``: mostly on no instance. ``visible``: instance-frames in which
    an instance of the category covers at least the evaluator's ``min_visible_px``;
    ``found``: those with a correct detection. ``frames_wrong``: frames with at least one
    wrong detection labelled with the category. ``*_by_range``: the same per depth bin.
    ``scores``: (score, correct) of every detection.
    """

    detections: int = 0
    correct: int = 0
    confused: int = 0
    hallucinated: int = 0
    visible: int = 0
    found: int = 0
    frames_wrong: int = 0
    visible_by_range: list[int] = field(default_factory=list)
    found_by_range: list[int] = field(default_factory=list)
    scores: list[tuple[float, bool]] = field(default_factory=list)

    def merge(self, other: CategoryCounts) -> None:
        """Add ``other``'s counts to these (same range bins)."""
        for f in fields(self):
            if f.name in ("visible_by_range", "found_by_range"):
                mine, theirs = getattr(self, f.name), getattr(other, f.name)
                if not mine:
                    mine.extend([0] * len(theirs))
                for i, v in enumerate(theirs):
                    mine[i] += v
            elif f.name == "scores":
                self.scores.extend(other.scores)
            else:
                setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))

    @property
    def precision(self) -> float:
        """Fraction of detections labelled with the category that are right (nan if none)."""
        return self.correct / self.detections if self.detections else math.nan

    @property
    def recall(self) -> float:
        """Fraction of visible instance-frames detected with the right label (nan if none)."""
        return self.found / self.visible if self.visible else math.nan

    def precision_at(self, threshold: float) -> float:
        """Precision of the detections with ``score >= threshold`` (nan if none)."""
        kept = [ok for s, ok in self.scores if s >= threshold]
        return sum(kept) / len(kept) if kept else math.nan

    def recall_by_range(self) -> list[float]:
        """Recall per depth bin (nan for empty bins)."""
        return [
            f / v if v else math.nan
            for f, v in zip(self.found_by_range, self.visible_by_range, strict=True)
        ]


class DetectionEvaluator:
    """Per-category, per-frame precision/recall of a detector against the instance buffer.

    Args:
        categories: instance id -> canonical category, as given to :class:`SimDetector`.
        min_visible_px: an instance counts as visible when it covers at least this many
            pixels (640x480 equivalent).
        range_edges_m: upper edges (m) of the depth bins for recall by range; instances
            beyond the last edge or without valid depth go to a final bin.
    """

    def __init__(
        self,
        categories: Mapping[int, str],
        min_visible_px: float = 100.0,
        range_edges_m: Sequence[float] = (1.0, 2.0, 3.0, 4.0, 5.0),
    ) -> None:
        self.categories = dict(categories)
        self.min_visible_px = float(min_visible_px)
        self.range_edges_m = tuple(float(e) for e in range_edges_m)
        self.frames = 0
        self.counts: dict[str, CategoryCounts] = {}

    def _get(self, category: str) -> CategoryCounts:
        if category not in self.counts:
            n = len(self.range_edges_m) + 1
            self.counts[category] = CategoryCounts(visible_by_range=[0] * n, found_by_range=[0] * n)
        return self.counts[category]

    def _bin(self, depth: float) -> int:
        if not math.isfinite(depth):
            return len(self.range_edges_m)
        for i, edge in enumerate(self.range_edges_m):
            if depth < edge:
                return i
        return len(self.range_edges_m)

    def add(self, observation: Observation, detections: Iterable[Detection]) -> None:
        """Score one frame's detections against its ``instance_ids`` buffer."""
        ids, depth = _check_buffers(observation, "DetectionEvaluator")
        self.frames += 1
        scale = ids.size / REFERENCE_PIXELS
        _, regions = _regions(ids, depth)
        by_id = {r.instance_id: r for r in regions}
        found: set[int] = set()
        wrong_labels: set[str] = set()
        for det in detections:
            counts = self._get(det.label)
            counts.detections += 1
            hits = ids[det.mask]
            hits = hits[hits > 0]
            owner = 0
            if hits.size * 2 > np.count_nonzero(det.mask):
                vals, cnt = np.unique(hits, return_counts=True)
                owner = int(vals[int(np.argmax(cnt))])
            true_cat = self.categories.get(owner) if owner else None
            ok = true_cat == det.label
            counts.scores.append((float(det.score), ok))
            if ok:
                counts.correct += 1
                found.add(owner)
            else:
                wrong_labels.add(det.label)
                if true_cat is None:
                    counts.hallucinated += 1
                else:
                    counts.confused += 1
        for label in wrong_labels:
            self._get(label).frames_wrong += 1
        for inst, reg in by_id.items():
            cat = self.categories.get(inst)
            if cat is None or reg.area < self.min_visible_px * scale:
                continue
            counts = self._get(cat)
            b = self._bin(reg.depth)
            counts.visible += 1
            counts.visible_by_range[b] += 1
            if inst in found:
                counts.found += 1
                counts.found_by_range[b] += 1

    def merge(self, other: DetectionEvaluator) -> None:
        """Add another evaluator's frames and counts (same range bins) to this one's."""
        if other.range_edges_m != self.range_edges_m:
            raise CognavError("DetectionEvaluator.merge: the evaluators' range bins differ")
        self.frames += other.frames
        for cat, counts in other.counts.items():
            self._get(cat).merge(counts)

    def total(self, categories: Iterable[str]) -> CategoryCounts:
        """The counts of several categories pooled (e.g. all goal categories)."""
        n = len(self.range_edges_m) + 1
        out = CategoryCounts(visible_by_range=[0] * n, found_by_range=[0] * n)
        for cat in categories:
            if cat in self.counts:
                out.merge(self.counts[cat])
        return out

    def range_labels(self) -> list[str]:
        """Names of the depth bins, e.g. ``["<1", "1-2", ..., ">5"]``."""
        edges = self.range_edges_m
        names = [f"<{edges[0]:g}"] if edges else []
        names += [f"{a:g}-{b:g}" for a, b in zip(edges[:-1], edges[1:], strict=True)]
        names.append(f">{edges[-1]:g}" if edges else "all")
        return names

    def format_table(self, categories: Sequence[str], threshold: float = 0.5) -> str:
        """A plain-text table: per category precision, precision at ``score >= threshold``,
        recall, recall per depth bin, wrong detections per frame; then a pooled row."""

        def f(v: float) -> str:
            return "  -  " if math.isnan(v) else f"{v:5.2f}"

        head = f"{'category':<12} {'dets':>6} {'prec':>5} {'p@' + format(threshold, 'g'):>5}"
        head += f" {'recall':>6} " + " ".join(f"{n:>5}" for n in self.range_labels())
        head += f" {'wrong/frame':>11} {'conf':>5} {'hall':>5}"
        lines = [head, "-" * len(head)]
        rows = [(c, self.counts.get(c)) for c in categories]
        rows.append(("goal (all 6)", self.total(GOAL_CATEGORIES)))
        for name, c in rows:
            if c is None:
                lines.append(f"{name:<12} {0:>6}")
                continue
            per_frame = c.frames_wrong / self.frames if self.frames else math.nan
            line = f"{name:<12} {c.detections:>6} {f(c.precision)} {f(c.precision_at(threshold))}"
            line += f" {f(c.recall):>6} " + " ".join(f(v) for v in c.recall_by_range())
            line += f" {per_frame:>11.4f} {c.confused:>5} {c.hallucinated:>5}"
            lines.append(line)
        return "\n".join(lines)
