"""The simulated detector: the world's instance buffer seen through a persistent noise model.

:class:`SimDetector` stands in for an open-vocabulary segmenter (Grounded-SAM, YOLO-World
and the like). It reads the world's int32 (H, W) instance buffer (0 = no object, ``k > 0`` =
the scene's instance ``k``) and reports :class:`~cognav.core.types.Detection` objects.

A real segmenter's errors are not independent per frame: they are properties of the
*object and the view*. The picture it calls "tv" is called "tv" again from the next pose,
often with a high score; the rug it reads as a "bed" stays a bed while it is in view. The
model is therefore built on *latent draws* keyed by the episode seed and a world anchor
(never by the step), so the same mistakes come back whenever the same thing is seen from
a similar pose:

* **view bins**: an instance seen from the camera falls in the bin ``(aspect, range)``
  — the world bearing from the camera to the instance's image centre in
  ``view_sector_deg`` sectors, its median depth in ``view_range_m`` steps. Nearby views
  share a bin, a walk around the object or towards it changes it.
* **latent draws**: ``z_inst`` (one per instance and episode) and ``z_view`` (one per
  instance, bin and episode), standard normal; a decision with marginal probability ``p``
  is taken when ``Phi(rho * z_inst + sqrt(1 - rho^2) * z_view) < p`` with
  ``rho = instance_correlation``: an instance that is misread from one view is likely
  misread from the others (its appearance is the cause), yet a new view can fix it.

Per frame:

1. **misses** (per frame, independent): a visible instance with pixel area ``A`` and median
   valid depth ``d`` (m) is detected with probability
   ``p = p_max * (1 - exp(-A' / area_scale_px)) * exp(-max(0, d - near_range_m) / range_decay_m)``,
   ``A' = A * reference_pixels / (H * W)`` (the area at 640x480). Instances under
   ``min_area_px`` are never detected.
2. **confusions** (persistent): each instance of category ``c`` has one look-alike label
   ``c'`` per episode, drawn from ``confusions[c]``; in a view bin it is reported as ``c'``
   when its latent draw is below ``sum(confusions[c]) * (1 + confusion_hardness_gain * h)``,
   ``h = 1 - p / p_max`` (small or far views are misread more).
3. **false positives** (anchored): (a) an instance seen from a view bin carries, with
   probability ``false_positive_rate`` (same latent scheme), a second detection with a
   hallucinated label — one per instance and episode, uniform over
   ``false_positive_categories`` (every detector class by default) minus its own — on its
   mask; (b) the walls and floor are cut into ``false_positive_patch_m`` cubes of the world
   frame; a cube is a hallucination anchor with probability
   ``false_positive_rate * false_positive_surface_factor``, with one label, one blob size
   (semi-axes in ``false_positive_radius_px``) and one score level per episode; while its
   structure pixels are in view (at least ``min_area_px``) it is reported there. Both
   kinds go through the miss model with one draw per anchor (and view bin), not per
   frame: a hallucination that is there stays there while its anchor is in view.
4. **masks**: the instance's pixels eroded (``cv2.erode``, elliptic kernel of radius 1-3 px
   growing with the area); masks smaller than ``min_area_px`` after erosion are dropped.
5. **scores**: ``base + gain * q + score_noise * (sqrt(s) * z_anchor + sqrt(1 - s) * z_frame)``
   with ``q = p / p_max``, ``s = score_view_share`` (a view's score level persists),
   nearly the same distribution for correct and confused labels, hallucinations from
   ``N(score_false_positive_mean, score_false_positive_sd)`` per anchor plus frame noise:
   no threshold separates right from wrong.

:class:`GTDetector` is the ablation: perfect labels, the same visibility rule (instances of
at least ``min_area_px``), recall 1, no confusions, no false positives.

:class:`DetectionEvaluator` measures per-category, per-frame precision and recall of any
detector against the instance buffer (``benchmarks/bench_detector.py``; the calibration
rule and figures are in ``docs/perception.md``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from statistics import NormalDist
from typing import Annotated, ClassVar

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import AfterValidator, Field, field_validator

from cognav.core.config import Config, FieldProblem, key_path
from cognav.core.errors import CognavError, UnknownCategoryError
from cognav.core.geometry import camera_axes, camera_centre, camera_rays
from cognav.core.types import BoolArray, Camera, Detection, FloatArray, IntArray, Observation
from cognav.perception._kernels import id_max, region_stats, structure_anchors
from cognav.perception.base import InstanceTruth
from cognav.scenes.categories import ALL_CATEGORIES, GOAL_CATEGORIES, canonical_category

#: Image area (pixels) that the pixel quantities of :class:`SimDetectorConfig` refer to.
REFERENCE_PIXELS = 640 * 480

#: Default category confusions: true category -> {look-alike label: probability that an
#: instance seen from one view bin is misread so, for an easy view (``h = 0``)}.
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


class GTDetectorConfig(Config):
    """Parameters of :class:`GTDetector` (perfect labels): ``min_area_px`` — instances
    smaller than this (px at 640x480, scaled with the image area) are not reported, the
    same visibility rule as :class:`SimDetectorConfig`'s.

    Raises:
        ConfigError: naming the field (``detector.<field>``).
    """

    _section: ClassVar[str] = "detector"

    min_area_px: float = Field(default=60.0, gt=0)


class SimDetectorConfig(Config):
    """Parameters of :class:`SimDetector`'s noise model (see the module docstring); the
    defaults are the ones calibrated in ``docs/perception.md``. Pixel quantities (``*_px``)
    refer to a 640x480 image and scale with the image area (radii with its square root).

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
    #: True category -> {look-alike label: probability per instance and view bin}, easy view.
    confusions: Mapping[_Category, Mapping[_Category, _Probability]] = Field(
        default_factory=_default_confusions
    )
    #: Confusion probabilities are multiplied by ``1 + gain * h``, ``h = 1 - p / p_max``.
    confusion_hardness_gain: float = Field(default=2.0, ge=0)
    #: Correlation of an instance's latent draws across its view bins (0: every bin
    #: independent; near 1: an instance is misread from every view or from none).
    instance_correlation: float = Field(default=0.8, ge=0, lt=1)
    #: Width (degrees) of the aspect sectors of a view bin.
    view_sector_deg: float = Field(default=45.0, gt=0, le=360)
    #: Depth step (m) of the range part of a view bin.
    view_range_m: float = Field(default=1.5, gt=0)
    #: Probability that an instance seen from a view bin also carries a hallucinated label.
    false_positive_rate: float = Field(default=0.20, ge=0, le=1)
    #: A structure patch is a hallucination anchor with probability
    #: ``false_positive_rate * false_positive_surface_factor`` (capped at 1).
    false_positive_surface_factor: float = Field(default=0.6, ge=0)
    #: Edge (m) of the world cubes that cut walls and floor into structure patches.
    false_positive_patch_m: float = Field(default=1.0, gt=0)
    #: Labels that hallucinations take (uniformly; never the object's own).
    false_positive_categories: tuple[_Category, ...] = ALL_CATEGORIES
    #: Semi-axes (px) of a structure hallucination's blob, drawn per anchor in this range.
    false_positive_radius_px: tuple[float, float] = (15.0, 60.0)
    #: Erosion radius 1 px below the first area (px), 2 px below the second, 3 px above.
    erosion_area_px: tuple[float, float] = (2500.0, 25000.0)
    #: Score of a correct label: ``base + gain * q + score_noise * z``, ``q = p / p_max``.
    score_true_base: float = 0.40
    score_true_gain: float = 0.45
    #: Score of a confused label: ``base + gain * q + score_noise * z``.
    score_confused_base: float = 0.38
    score_confused_gain: float = 0.42
    #: Standard deviation of the score noise ``z``.
    score_noise: float = Field(default=0.12, ge=0)
    #: Share of the score noise's variance that is fixed per anchor and view bin.
    score_view_share: float = Field(default=0.6, ge=0, le=1)
    #: Score level of a hallucination anchor: ``N(mean, sd)``, plus the frame noise.
    score_false_positive_mean: float = 0.78
    score_false_positive_sd: float = Field(default=0.10, ge=0)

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


# -------------------------------------------------------------------------- latent draws

_MASK64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_STD_NORMAL = NormalDist()

# Tags of the latent streams (so that no two decisions share a draw).
_T_FRAME_DET = 1
_T_FRAME_SCORE = 2
_T_INST = 3
_T_VIEW_CONF = 4
_T_LOOKALIKE = 5
_T_VIEW_FP = 6
_T_FP_LABEL = 7
_T_VIEW_SCORE = 8
_T_INST_FP = 9
_T_PATCH = 10
_T_PATCH_ATTR = 11


def _mix64(x: int) -> int:
    """The splitmix64 finaliser of a 64-bit integer."""
    x &= _MASK64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK64
    return x ^ (x >> 31)


def _hash(*keys: int) -> int:
    h = 0
    for k in keys:
        h = _mix64(h ^ ((int(k) * _GOLDEN) & _MASK64))
    return h


def _unit(*keys: int) -> float:
    """A uniform draw in (0, 1) that is a pure function of ``keys``."""
    return ((_hash(*keys) >> 11) + 0.5) / float(1 << 53)


def _normal(*keys: int) -> float:
    """A standard-normal draw that is a pure function of ``keys``."""
    return _STD_NORMAL.inv_cdf(_unit(*keys))


#: Pixel stride of the grid on which structure patches are looked up.
_PATCH_STRIDE = 4


@functools.lru_cache(maxsize=8)
def _grid_rays(camera: Camera, stride: int) -> FloatArray:
    """Camera-frame rays (N, 3) float32 of the ``stride`` pixel grid, row-major."""
    rays = camera_rays(camera)[::stride, ::stride]
    return np.ascontiguousarray(rays.reshape(-1, 3))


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
    they refer to (int32 (H, W), <= 0 where there is no instance)."""
    n_labels = int(id_max(ids))
    if n_labels <= 0:
        return np.zeros(ids.shape, dtype=np.int32), []
    lut: npt.NDArray[np.int64] | None = None
    if n_labels <= _MAX_DIRECT_ID:
        # ids <= 0 count as no instance in region_stats and never equal a region's label
        labels = np.ascontiguousarray(ids, dtype=np.int32)
    else:
        positive = ids > 0
        uniq, inverse = np.unique(ids[positive], return_inverse=True)
        labels = np.zeros(ids.shape, dtype=np.int32)
        labels[positive] = (inverse + 1).astype(np.int32)
        lut = uniq.astype(np.int64)
        n_labels = int(labels.max())
    count, r0, r1, c0, c1, median = region_stats(labels, depth, n_labels)
    out: list[_Region] = []
    for label in np.flatnonzero(count).tolist():
        box = (slice(int(r0[label]), int(r1[label])), slice(int(c0[label]), int(c1[label])))
        inst = int(lut[label - 1]) if lut is not None else int(label)
        out.append(_Region(inst, int(label), box, int(count[label]), float(median[label])))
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


def _canonical_categories(categories: Mapping[int, str], who: str) -> dict[int, str]:
    out: dict[int, str] = {}
    for key, name in categories.items():
        if isinstance(key, bool) or not isinstance(key, int | np.integer) or key <= 0:
            raise CognavError(f"{who}.categories: instance id {key!r} is not an int > 0")
        try:
            out[int(key)] = canonical_category(name)
        except UnknownCategoryError as exc:
            raise CognavError(f"{who}.categories[{key}]: {exc}") from None
    return out


def _camera_matches(observation: Observation, shape: tuple[int, int]) -> bool:
    cam = observation.camera
    return (cam.height, cam.width) == shape


# ------------------------------------------------------------------------------- detector


class SimDetector:
    """The embedded :class:`~cognav.perception.base.Detector` (see the module docstring).

    Args:
        categories: the simulator's instance id -> category name (aliases are
            canonicalised). Ids in the buffer that are not in the mapping are ignored.
        config: the noise model.
        seed: the initial episode seed; :meth:`reset` replaces it.
        frames: where each frame's int32 (H, W) instance buffer comes from (the world's
            :meth:`~cognav.perception.base.InstanceTruth.instance_ids`); None: from
            ``observation.instance_ids`` (hand-made observations in tests and benchmarks).
            :meth:`from_truth` builds the detector of a world.

    Detections are a pure function of ``(seed, observation, buffer)``: the persistent
    errors come from latent draws keyed by the seed and world anchors (instances and their
    view bins, structure patches), the per-frame noise from ``(seed, observation.step)``.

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
        self.categories = _canonical_categories(categories, "SimDetector")
        self._seed = int(seed)
        self._rows: dict[str, tuple[tuple[str, ...], npt.NDArray[np.float64]]] = {}
        for src, row in self.config.confusions.items():
            if row:
                names = tuple(row)
                self._rows[src] = (names, np.cumsum([row[n] for n in names], dtype=np.float64))
        self._inst_cache: dict[tuple[int, int], float] = {}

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
        """Start an episode: new latent draws (new persistent errors) from ``seed``."""
        self._seed = int(seed)
        self._inst_cache.clear()

    # ------------------------------------------------------------ latent draws
    def _z_inst(self, inst: int, tag: int) -> float:
        key = (inst, tag)
        z = self._inst_cache.get(key)
        if z is None:
            z = _normal(self._seed, tag, inst)
            self._inst_cache[key] = z
        return z

    def _view_unit(self, inst: int, view: tuple[int, int], tag_inst: int, tag_view: int) -> float:
        """``Phi(rho z_inst + sqrt(1 - rho^2) z_view)``: uniform, correlated across views."""
        rho = self.config.instance_correlation
        z = rho * self._z_inst(inst, tag_inst)
        z += math.sqrt(1.0 - rho * rho) * _normal(self._seed, tag_view, inst, *view)
        return _STD_NORMAL.cdf(z)

    def _view_bin(
        self, observation: Observation, reg: _Region, dist: float, rays: FloatArray | None
    ) -> tuple[int, int]:
        """(aspect sector, range step) of the view of ``reg``."""
        bearing = observation.pose.yaw
        if rays is not None:
            rs, cs = reg.box
            ray = rays[(rs.start + rs.stop - 1) // 2, (cs.start + cs.stop - 1) // 2]
            world = ray.astype(np.float64) @ camera_axes(observation.pose.yaw, observation.tilt)
            if abs(world[0]) + abs(world[1]) > 1e-9:
                bearing = math.atan2(float(world[1]), float(world[0]))
        sector = math.radians(self.config.view_sector_deg)
        aspect = int(math.floor((bearing % (2.0 * math.pi)) / sector))
        return aspect, int(math.floor(dist / self.config.view_range_m))

    def _score(self, base: float, view_z: float, frame_z: float) -> float:
        s = self.config.score_view_share
        noise = math.sqrt(s) * view_z + math.sqrt(1.0 - s) * frame_z
        return _clip01(base + self.config.score_noise * noise)

    # ------------------------------------------------------------------ detect
    def detect(self, observation: Observation) -> list[Detection]:
        """Detections in one frame, highest score first; masks are bool (H, W).

        Raises:
            CognavError: if there is no instance buffer or its shape does not match the
            depth image.
        """
        frame_ids = self._frames() if self._frames is not None else None
        ids, depth = _check_buffers(observation, "SimDetector", frame_ids)
        cfg = self.config
        h, w = ids.shape
        scale = (h * w) / REFERENCE_PIXELS
        min_area = max(1.0, cfg.min_area_px * scale)
        labels, regions = _regions(ids, depth)
        max_range = float(observation.camera.max_depth)
        rays = camera_rays(observation.camera) if _camera_matches(observation, (h, w)) else None
        seed, step = self._seed, int(observation.step)

        out: list[Detection] = []
        for reg in regions:
            if reg.area < min_area:
                continue
            true_cat = self.categories.get(reg.instance_id)
            if true_cat is None:
                continue
            inst = reg.instance_id
            area_ref = reg.area / scale
            dist = reg.depth if math.isfinite(reg.depth) else max_range
            p = cfg.detection_probability(area_ref, dist)
            q = p / cfg.p_max
            view = self._view_bin(observation, reg, dist, rays)
            hit = _unit(seed, _T_FRAME_DET, step, inst) < p
            fp_label = self._object_false_positive(inst, true_cat, view)
            # A hallucination is as persistent as its anchor: one draw per view bin.
            fp_hit = fp_label is not None and _unit(seed, _T_VIEW_FP, inst, *view, 1) < p
            if not hit and not fp_hit:
                continue
            mask = self._eroded_mask(labels, reg, area_ref, scale)
            if np.count_nonzero(mask) < min_area:
                continue
            if hit:
                label, confused = self._label(inst, true_cat, view, 1.0 - q)
                if confused:
                    base = cfg.score_confused_base + cfg.score_confused_gain * q
                else:
                    base = cfg.score_true_base + cfg.score_true_gain * q
                view_z = _normal(seed, _T_VIEW_SCORE, inst, *view)
                frame_z = _normal(seed, _T_FRAME_SCORE, step, inst)
                out.append(Detection(mask, label, self._score(base, view_z, frame_z)))
            if fp_hit and fp_label is not None:
                level = cfg.score_false_positive_mean + cfg.score_false_positive_sd * _normal(
                    seed, _T_VIEW_SCORE, inst, *view, 1
                )
                frame_z = _normal(seed, _T_FRAME_SCORE, step, inst, 1)
                score = _clip01(
                    level + cfg.score_noise * math.sqrt(1.0 - cfg.score_view_share) * frame_z
                )
                out.append(Detection(mask, fp_label, score))

        if rays is not None:
            out.extend(self._surface_false_positives(observation, ids, depth, scale, min_area))
        out.sort(key=lambda d: -d.score)
        return out

    def _label(
        self, inst: int, true_cat: str, view: tuple[int, int], hardness: float
    ) -> tuple[str, bool]:
        """The reported label of instance ``inst`` seen from ``view``: its look-alike when
        its latent draw for that view falls under the confusion probability."""
        row = self._rows.get(true_cat)
        if row is None:
            return true_cat, False
        names, cum = row
        total = float(cum[-1])
        if total <= 0.0:
            return true_cat, False
        p_conf = min(1.0, total * (1.0 + self.config.confusion_hardness_gain * hardness))
        if self._view_unit(inst, view, _T_INST, _T_VIEW_CONF) >= p_conf:
            return true_cat, False
        u = _unit(self._seed, _T_LOOKALIKE, inst) * total
        k = int(np.searchsorted(cum, u, side="right"))
        return names[min(k, len(names) - 1)], True

    def _object_false_positive(self, inst: int, true_cat: str, view: tuple[int, int]) -> str | None:
        """The hallucinated label instance ``inst`` carries from ``view``, if any."""
        cfg = self.config
        if cfg.false_positive_rate <= 0.0:
            return None
        if self._view_unit(inst, view, _T_INST_FP, _T_VIEW_FP) >= cfg.false_positive_rate:
            return None
        choices = [c for c in cfg.false_positive_categories if c != true_cat]
        if not choices:
            return None
        u = _unit(self._seed, _T_FP_LABEL, inst)
        return choices[min(int(u * len(choices)), len(choices) - 1)]

    def _surface_false_positives(
        self,
        observation: Observation,
        ids: IntArray,
        depth: FloatArray,
        scale: float,
        min_area: float,
    ) -> list[Detection]:
        """Hallucinations anchored on structure patches (walls, floor) in view."""
        cfg = self.config
        rate = min(1.0, cfg.false_positive_rate * cfg.false_positive_surface_factor)
        if rate <= 0.0:
            return []
        stride = _PATCH_STRIDE
        sub_ids = ids[::stride, ::stride]
        sub_depth = depth[::stride, ::stride]
        gh, gw = sub_ids.shape
        axes = camera_axes(observation.pose.yaw, observation.tilt).astype(np.float32)
        centre = camera_centre(observation.pose, observation.camera).astype(np.float32)
        flat, cells, structure = structure_anchors(
            np.ascontiguousarray(sub_ids),
            np.ascontiguousarray(sub_depth, dtype=np.float32),
            _grid_rays(observation.camera, stride),
            axes,
            centre,
            1.0 / cfg.false_positive_patch_m,
            np.uint64(_hash(self._seed, _T_PATCH)),
            np.uint64(int(rate * float(1 << 53))),
        )
        if structure * stride * stride < min_area or flat.size == 0:
            return []
        vs, us = np.divmod(flat, gw)
        h, w = ids.shape
        out: list[Detection] = []
        step = int(observation.step)
        # The anchors in lexicographic order of their cubes (np.unique(cells, axis=0)'s
        # order), each with its pixels in grid order (a stable sort keeps it).
        order = np.lexsort((cells[:, 2], cells[:, 1], cells[:, 0]))
        sorted_cells = cells[order]
        change = np.ones(order.size, dtype=np.bool_)
        change[1:] = np.any(sorted_cells[1:] != sorted_cells[:-1], axis=1)
        starts = np.flatnonzero(change).tolist()
        ends = [*starts[1:], int(order.size)]
        for a, b in zip(starts, ends, strict=True):
            if (b - a) * stride * stride < min_area:
                continue
            cell = tuple(int(c) for c in sorted_cells[a])
            sel = order[a:b]
            rv, ru = vs[sel], us[sel]
            cv, cu = float(rv.mean()), float(ru.mean())
            lo, hi = cfg.false_positive_radius_px
            ra = (lo + (hi - lo) * _unit(self._seed, _T_PATCH_ATTR, 1, *cell)) * math.sqrt(scale)
            rb = (lo + (hi - lo) * _unit(self._seed, _T_PATCH_ATTR, 2, *cell)) * math.sqrt(scale)
            ra, rb = max(1.0, ra / stride), max(1.0, rb / stride)
            keep = ((rv - cv) / rb) ** 2 + ((ru - cu) / ra) ** 2 <= 1.0
            rv, ru = rv[keep], ru[keep]
            area = rv.size * stride * stride
            if area < min_area:
                continue
            d = float(np.median(sub_depth[rv, ru]))
            p = cfg.detection_probability(area / scale, d)
            if _unit(self._seed, _T_PATCH_ATTR, 5, *cell) >= p:  # one draw per anchor
                continue
            # The patch's grid pixels blown up to stride x stride blocks, within its box.
            r0, r1 = int(rv.min()), int(rv.max()) + 1
            c0, c1 = int(ru.min()), int(ru.max()) + 1
            small = np.zeros((r1 - r0, c1 - c0), dtype=np.bool_)
            small[rv - r0, ru - c0] = True
            top, left = r0 * stride, c0 * stride
            bottom, right = min(h, r1 * stride), min(w, c1 * stride)
            free = (ids[top:bottom, left:right] <= 0) & (depth[top:bottom, left:right] > 0.0)
            block = np.repeat(np.repeat(small, stride, axis=0), stride, axis=1)
            block = block[: bottom - top, : right - left] & free
            if np.count_nonzero(block) < min_area:
                continue
            mask = np.zeros((h, w), dtype=np.bool_)
            mask[top:bottom, left:right] = block
            names = cfg.false_positive_categories
            u = _unit(self._seed, _T_PATCH_ATTR, 3, *cell)
            label = names[min(int(u * len(names)), len(names) - 1)]
            level = cfg.score_false_positive_mean + cfg.score_false_positive_sd * _normal(
                self._seed, _T_PATCH_ATTR, 4, *cell
            )
            frame_z = _normal(self._seed, _T_FRAME_SCORE, step, *cell, 2)
            noise = cfg.score_noise * math.sqrt(1.0 - cfg.score_view_share) * frame_z
            out.append(Detection(mask, label, _clip01(level + noise)))
        return out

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


class GTDetector:
    """Perfect labels for ablations (:class:`~cognav.perception.base.Detector`): every
    known instance covering at least ``config.min_area_px`` (640x480 equivalent) is reported
    with its true category, its exact pixels as mask and score 1.0, largest first; no
    misses above the minimum size, no confusions, no false positives. Arguments as
    :class:`SimDetector`'s.
    """

    def __init__(
        self,
        categories: Mapping[int, str],
        config: GTDetectorConfig | None = None,
        frames: Callable[[], IntArray | None] | None = None,
    ) -> None:
        self.config = config or GTDetectorConfig()
        self._frames = frames
        self.categories = _canonical_categories(categories, "GTDetector")

    @classmethod
    def from_truth(cls, truth: InstanceTruth, config: GTDetectorConfig | None = None) -> GTDetector:
        """The detector of a world (its categories and, every frame, its instance buffer)."""
        return cls(truth.instance_categories(), config, frames=truth.instance_ids)

    def reset(self, seed: int) -> None:
        """Nothing to draw: the detector is deterministic."""

    def detect(self, observation: Observation) -> list[Detection]:
        """Every visible known instance with its true label (masks bool (H, W))."""
        frame_ids = self._frames() if self._frames is not None else None
        ids, depth = _check_buffers(observation, "GTDetector", frame_ids)
        h, w = ids.shape
        min_area = max(1.0, self.config.min_area_px * (h * w) / REFERENCE_PIXELS)
        labels, regions = _regions(ids, depth)
        found: list[tuple[int, Detection]] = []
        for reg in regions:
            cat = self.categories.get(reg.instance_id)
            if cat is None or reg.area < min_area:
                continue
            mask = np.zeros((h, w), dtype=np.bool_)
            mask[reg.box] = labels[reg.box] == reg.label
            found.append((reg.area, Detection(mask, cat, 1.0)))
        found.sort(key=lambda t: -t[0])
        return [d for _, d in found]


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
