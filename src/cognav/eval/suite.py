"""Evaluation suites: scenes x episodes x variants (agents, ablations, LLM swaps) in one YAML.

A suite file (examples under ``configs/``)::

    name: smoke                     # names the suite in summary.json
    scenes: procedural:0:2          # scene SPEC, or a list of SPECs (env: sim)
    episodes: sample:2              # sample:N per scene, or a path/glob of .json.gz files
    env: sim                        # sim | habitat (habitat_config: FILE; habitat's own
                                    # episodes and scenes: no scenes/episodes keys)
    seed: 0                         # episode sampling and agents' seed
    max_episodes: null              # keep the first N (scene, episode) pairs
    categories: null                # keep only episodes of these goal categories
    workers: 1                      # parallel workers, 0 = one per CPU (--workers wins)
    sim:                            # cognav.sim.env.SimConfig fields
      max_steps: 500
      protocol: habitat             # habitat | semexp (SemExp's Gibson measures, sliding on)
      allow_sliding: null           # null: the protocol's (habitat no, semexp yes)
      camera: {width: 640, height: 480}
    save_traces: null               # trace.json per episode (null: for cognav variants)
    save_frames: false              # first-person JPEGs and cognitive-map PNGs
    variants:                       # also accepted as "agents"
      - name: fbe
        agent: fbe
      - name: cognav-llm
        agent: cognav
        engine: llm                 # evidence | llm
        scorer: embedded            # embedded | prior | llm
        states: [BS, CS, OT, CV, TC]
        decide_every: 10
        max_episodes: 6             # this row runs only the first 6 pairs (slow LLM rows)
        prompt_ablation: null       # only_categories | no_edges | no_room_type | ...
        llm: {backend: replay, model: ..., cache_path: ...}
        policy: {}                  # extra PolicyConfig fields
        prompts: {}                 # extra PromptOptions fields
        vlm: {}                     # a vision model for the scene graph (LLMConfig keys)

Paths inside (scene files, episode files, LLM cache and model files) are relative to the
working directory, like the command line's. Every key is checked: an unknown key or a bad
value is a :class:`SuiteError` whose one-line message names the file and the key
(``suite.yaml: variants[1].engine: Input should be 'evidence' or 'llm' (got 'gpt')``).

``--set KEY=VALUE`` overrides (:func:`apply_override`) address keys with dots; a list item
by its index or, for ``variants``, by its name (``variants.cognav.engine=llm``); the value
is parsed as YAML (``--set sim.camera.width=160``, ``--set 'scenes=[procedural:0:1]'``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import yaml
from pydantic import (
    AliasChoices,
    BaseModel,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    field_validator,
    model_validator,
)

from cognav.agents.specs import AgentSpec, spec_from_mapping
from cognav.core.errors import CognavError, InputFileError

if TYPE_CHECKING:
    from cognav.eval.pairs import RunItem
    from cognav.scenes.scene import Scene
    from cognav.sim.env import SimConfig
    from cognav.sim.episodes import Episode

__all__ = [
    "CameraSettings",
    "SimSettings",
    "SuiteConfig",
    "SuiteError",
    "apply_override",
    "load_suite",
    "offline_suite",
    "suite_from_mapping",
]


class SuiteError(CognavError):
    """A bad suite file or override; the message names the file and the key."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CameraSettings(_Strict):
    """:class:`cognav.core.types.Camera` fields (pixels, degrees, metres)."""

    width: int = Field(default=640, ge=16, le=4096)
    height: int = Field(default=480, ge=16, le=4096)
    hfov_deg: float = Field(default=79.0, gt=0.0, lt=180.0)
    height_m: float = Field(default=0.88, gt=0.0)
    min_depth: float = Field(default=0.5, ge=0.0)
    max_depth: float = Field(default=5.0, gt=0.0)

    @model_validator(mode="after")
    def _depths(self) -> CameraSettings:
        if self.max_depth <= self.min_depth:
            raise ValueError("max_depth must be greater than min_depth")
        return self


class SimSettings(_Strict):
    """:class:`cognav.sim.env.SimConfig` fields (metres, degrees, steps).

    ``protocol``: the measurement protocol, ``habitat`` (default) or ``semexp``
    (:mod:`cognav.sim.protocols`). ``allow_sliding``: whether a blocked forward step slides
    along the wall; None (default) takes the protocol's (off for habitat, on for semexp).
    Both are left out of the fingerprint at their defaults (habitat, no sliding), so results
    recorded before they existed still resume.
    """

    forward_step: float = Field(default=0.25, gt=0.0)
    turn_angle: float = Field(default=30.0, gt=0.0, le=180.0)
    tilt_angle: float = Field(default=30.0, gt=0.0, le=90.0)
    max_tilt: float = Field(default=90.0, ge=0.0, le=90.0)
    max_steps: int = Field(default=500, ge=1)
    success_distance: float = Field(default=0.1, gt=0.0)
    view_point_radius: float = Field(default=1.0, gt=0.0)
    camera: CameraSettings = Field(default_factory=CameraSettings)
    protocol: str = "habitat"
    allow_sliding: bool | None = None

    @field_validator("protocol")
    @classmethod
    def _protocol(cls, v: str) -> str:
        from cognav.sim.protocols import check_protocol

        try:
            return check_protocol(v)
        except CognavError as e:
            raise ValueError(str(e).removeprefix("protocol: ")) from None

    @property
    def sliding(self) -> bool:
        """Whether forward steps slide: ``allow_sliding``, else the protocol's default."""
        from cognav.sim.protocols import default_sliding

        if self.allow_sliding is not None:
            return self.allow_sliding
        return default_sliding(self.protocol)

    def to_config(self) -> SimConfig:
        from cognav.core.types import Camera
        from cognav.sim.env import SimConfig

        fields = self.model_dump()
        camera = Camera(**fields.pop("camera"))
        fields["allow_sliding"] = self.sliding
        return SimConfig(camera=camera, **fields)

    def fingerprint_fields(self) -> dict[str, Any]:
        """The settings as the fingerprint sees them: every field, with ``protocol`` and
        ``allow_sliding`` left out when they change nothing (habitat, no sliding)."""
        data = self.model_dump(mode="json")
        if data["protocol"] == "habitat":
            del data["protocol"]
        data["allow_sliding"] = self.sliding
        if not data["allow_sliding"]:
            del data["allow_sliding"]
        return data


def _variants(value: Any) -> Any:
    """Each variant mapping validated into its agent's spec (an already built spec is kept)."""
    if not isinstance(value, list):
        return value
    out = []
    for i, item in enumerate(value):
        if isinstance(item, AgentSpec):
            out.append(item)
            continue
        try:
            out.append(spec_from_mapping(item, where=f"variants[{i}]"))
        except CognavError as e:
            raise _VariantProblem(str(e)) from None
    return out


class _VariantProblem(ValueError):
    """A variant's own one-line error, passed through pydantic unchanged."""


class SuiteConfig(_Strict):
    """A validated suite (see the module docstring)."""

    name: str
    #: Scene SPEC(s) (``env: sim``; with ``env: habitat`` habitat's dataset names them).
    scenes: str | list[str] | None = None
    #: Episode SPEC (``env: sim``; with ``env: habitat`` the episodes are habitat's own).
    episodes: str | None = None
    #: Episode sampling and agents' seed (numpy seeds are non-negative).
    seed: int = Field(default=0, ge=0)
    max_episodes: int | None = Field(default=None, ge=1)
    categories: list[str] | None = None
    #: Parallel workers; 0 = one per CPU (per cluster CPU with Ray).
    workers: int = Field(default=1, ge=0, le=4096)
    sim: SimSettings = Field(default_factory=SimSettings)
    #: Where episodes run: ``sim`` (the embedded simulator) or ``habitat`` (habitat-lab's
    #: ObjectNav task of ``habitat_config``; needs habitat-sim and habitat-lab).
    env: Literal["sim", "habitat"] = "sim"
    #: habitat-lab's task config file (``env: habitat`` only).
    habitat_config: str | None = None
    variants: list[SerializeAsAny[AgentSpec]] = Field(
        min_length=1, validation_alias=AliasChoices("variants", "agents")
    )
    save_traces: bool | None = None
    save_frames: bool = False
    #: Steps between saved first-person frames (the last frame is always saved).
    frame_every: int = Field(default=1, ge=1)
    #: Saved frames are downscaled to at most this width (px).
    frame_width: int = Field(default=320, ge=32, le=1280)
    #: Steps between saved cognitive-map pictures; null: at every decision step.
    map_every: int | None = Field(default=None, ge=1)

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("must not be empty")
        return v

    @field_validator("scenes")
    @classmethod
    def _scenes(cls, v: str | list[str]) -> str | list[str]:
        if isinstance(v, list) and not v:
            raise ValueError("needs at least one scene SPEC")
        return v

    @field_validator("variants", mode="before")
    @classmethod
    def _specs(cls, v: Any) -> Any:
        return _variants(v)

    @field_validator("categories")
    @classmethod
    def _categories(cls, v: list[str] | None) -> list[str] | None:
        if v is None:
            return None
        from cognav.core.errors import UnknownCategoryError
        from cognav.scenes.categories import canonical_category

        try:
            return [canonical_category(c) for c in v]
        except UnknownCategoryError as e:
            raise ValueError(str(e)) from None

    @model_validator(mode="after")
    def _env(self) -> SuiteConfig:
        if self.env != "habitat":
            if self.habitat_config is not None:
                raise _VariantProblem("habitat_config: only with env: habitat")
            for key in ("scenes", "episodes"):
                if getattr(self, key) is None:
                    raise _VariantProblem(f"{key}: required key missing")
            return self
        # refused rather than ignored: a user who names scenes expects them to be run
        for key in ("scenes", "episodes"):
            if getattr(self, key) is not None:
                raise _VariantProblem(
                    f"{key}: not with env: habitat (the episodes and scenes are those of "
                    "habitat's dataset in habitat_config; choose them there, e.g. "
                    "habitat.dataset.split / content_scenes)"
                )
        from cognav.core.errors import CognavError
        from cognav.eval.envs import check_env_kind

        try:
            check_env_kind(self.env)
        except CognavError as e:
            raise _VariantProblem(str(e)) from None
        if not self.habitat_config:
            raise _VariantProblem("env habitat: needs habitat_config (--habitat-config FILE)")
        return self

    @model_validator(mode="after")
    def _unique(self) -> SuiteConfig:
        seen: set[str] = set()
        for v in self.variants:
            if v.label in seen:
                raise ValueError(f"variants: two variants are named {v.label!r}; name each one")
            seen.add(v.label)
        return self

    # ------------------------------------------------------------------ views
    @property
    def scene_specs(self) -> list[str]:
        """The scene SPECs (none with ``env: habitat``)."""
        if self.scenes is None:
            return []
        return [self.scenes] if isinstance(self.scenes, str) else list(self.scenes)

    def variant(self, name: str) -> AgentSpec:
        for v in self.variants:
            if v.label == name:
                return v
        raise SuiteError(f"suite {self.name}: no variant named {name!r}")

    def traces_for(self, variant: AgentSpec) -> bool:
        """Whether ``variant``'s episodes get a trace.json (variant, then suite setting;
        by default only CogNav variants, whose traces hold the decisions)."""
        for flag in (variant.save_traces, self.save_traces):
            if flag is not None:
                return flag
        return variant.traces_by_default or self.save_frames

    def fingerprint(self, variant: AgentSpec) -> str:
        """A short hash of everything that changes ``variant``'s episodes here (its agent's
        semantics, the simulator settings, the seed); results recorded under another
        fingerprint are not resumed. With ``env: habitat`` the environment and its config
        file (as given) are part of it; ``env: sim`` fingerprints are unchanged."""
        sim = self.sim.fingerprint_fields()
        if self.env != "sim":
            sim = {**sim, "env": self.env, "habitat_config": self.habitat_config}
        return variant.fingerprint(sim=sim, seed=self.seed)

    def fingerprints(self) -> dict[str, str]:
        return {v.label: self.fingerprint(v) for v in self.variants}

    def to_yaml(self) -> str:
        """The resolved suite as YAML (every default written out)."""
        data = self.model_dump(mode="json")
        return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)

    # --------------------------------------------------------------- episodes
    def load_items(self) -> list[RunItem]:
        """Every episode to run, checked before anything runs: ``env: sim``, the scenes and
        episodes paired (:meth:`load_pairs`); ``env: habitat``, habitat's own dataset
        episodes (filtered by ``categories``, cut to ``max_episodes``), with no cognav
        scene. Raises CognavError (one line) for bad input."""
        from cognav.eval.envs import habitat_episode_list, uses_cognav_scenes
        from cognav.eval.pairs import habitat_items, items_of_pairs

        if uses_cognav_scenes(self.env):
            return items_of_pairs(self.load_pairs())
        episodes = habitat_episode_list(self.habitat_config)
        if self.categories is not None:
            keep = set(self.categories)
            episodes = [e for e in episodes if e.object_category in keep]
        items = habitat_items(episodes, where=f"habitat_config {self.habitat_config}")
        if self.max_episodes is not None:
            items = items[: self.max_episodes]
        if not items:
            raise SuiteError(
                f"suite {self.name}: no episode to run (habitat_config {self.habitat_config})"
            )
        return items

    def load_pairs(self) -> list[tuple[Scene, Episode]]:
        """Load the scenes and episodes and pair them (filtered by ``categories``, cut to
        ``max_episodes``). Raises CognavError (naming the spec or file) for bad input,
        SuiteError for ``env: habitat`` (no cognav scenes: :meth:`load_items`)."""
        from cognav.eval.pairs import load_episodes, match_episodes
        from cognav.scenes.spec import load_scenes

        if self.episodes is None or self.scenes is None:
            raise SuiteError(
                f"suite {self.name}: env {self.env} runs its own episodes, not cognav scenes"
            )

        scenes: list[Scene] = []
        names: set[str] = set()
        for spec in self.scene_specs:
            for scene in load_scenes(spec):
                if scene.name in names:
                    raise SuiteError(f"scenes: two scenes are named {scene.name!r} ({spec})")
                names.add(scene.name)
                scenes.append(scene)
        from cognav.sim.protocols import check_scene

        for scene in scenes:  # before any episode runs
            check_scene(self.sim.protocol, scene)
        episodes = load_episodes(self.episodes, scenes, self.seed)
        if self.categories is not None:
            keep = set(self.categories)
            episodes = [e for e in episodes if e.object_category in keep]
        pairs = match_episodes(scenes, episodes)
        if self.max_episodes is not None:
            pairs = pairs[: self.max_episodes]
        if not pairs:
            raise SuiteError(f"suite {self.name}: no episode to run (episodes: {self.episodes})")
        return pairs


# ----------------------------------------------------------------- loading


def _loc(loc: Sequence[int | str]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _one_line(exc: ValidationError, where: str) -> str:
    errors = exc.errors()
    first = errors[0]
    cause = (first.get("ctx") or {}).get("error")
    if isinstance(cause, _VariantProblem):
        return f"{where}: {cause}"
    loc = [
        p for p in first.get("loc", ()) if not (isinstance(p, str) and p.startswith("function-"))
    ]
    # pydantic names the branch of a union ("str", "list[str]") in the location: drop it
    loc = [p for p in loc if p not in ("str", "list[str]", "int", "float", "bool")]
    name = _loc(loc)
    kind = first.get("type")
    if kind == "extra_forbidden":
        msg = f"{name}: unknown key"
    elif kind == "missing":
        msg = f"{name}: required key missing"
    else:
        text = str(first.get("msg", "invalid value")).removeprefix("Value error, ")
        msg = f"{name}: {text}" if name else text
        if "input" in first and name and not isinstance(first["input"], dict | list):
            msg += f" (got {first['input']!r})"
    if len(errors) > 1:
        msg += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
    return f"{where}: {msg}"


def suite_from_mapping(data: Mapping[str, Any], where: str = "suite") -> SuiteConfig:
    """Validate a suite mapping; raises SuiteError whose message starts with ``where``."""
    if not isinstance(data, Mapping):
        raise SuiteError(f"{where}: expected a mapping of suite settings")
    try:
        suite = SuiteConfig.model_validate(dict(data))
    except ValidationError as exc:
        raise SuiteError(_one_line(exc, where)) from None
    return suite


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Apply one ``KEY=VALUE`` override to a raw suite mapping in place (module docstring).

    Raises:
        SuiteError: a malformed assignment or a path that does not exist (naming it).
    """
    key, sep, raw = assignment.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SuiteError(f"--set {assignment!r}: expected KEY=VALUE, e.g. sim.max_steps=100")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except (yaml.YAMLError, ValueError, TypeError, RecursionError) as e:
        raise SuiteError(f"--set {key}: value is not valid YAML ({_first_line(e)})") from None
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = ".".join(parts[: i + 1])
        if isinstance(node, list):
            idx = _list_index(node, part)
            if idx is None:
                raise SuiteError(f"--set {key}: {here}: no list item {part!r}")
            if last:
                node[idx] = value
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if part == "agents" and "agents" not in node and "variants" in node:
                part = "variants"
            if last:
                node[part] = value
            else:
                if part not in node or node[part] is None:
                    node[part] = {}
                node = node[part]
        else:
            raise SuiteError(f"--set {key}: {'.'.join(parts[:i])} is not a mapping or a list")


def _list_index(items: list[Any], part: str) -> int | None:
    if part.lstrip("-").isdigit():
        idx = int(part)
        return idx if -len(items) <= idx < len(items) else None
    for j, item in enumerate(items):
        if isinstance(item, dict) and (item.get("name") or item.get("agent")) == part:
            return j
    return None


def _first_line(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    return lines[0] if lines else type(e).__name__


def _unshare(obj: Any) -> Any:
    """A copy of nested dicts and lists with no object shared between two places."""
    if isinstance(obj, dict):
        return {k: _unshare(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unshare(v) for v in obj]
    return obj


def load_suite(path: str | Path, overrides: Sequence[str] = ()) -> SuiteConfig:
    """Read, override and validate a suite YAML file.

    Raises:
        InputFileError: a missing or unreadable file, or not YAML.
        SuiteError: an unknown key, a bad value or a bad override (naming it).
    """
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise InputFileError(p, "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputFileError(p, f"cannot read ({e})") from None
    except yaml.YAMLError as e:
        raise InputFileError(p, f"not valid YAML ({_first_line(e)})") from None
    except (ValueError, TypeError, RecursionError) as e:  # e.g. a date that is no date
        raise InputFileError(p, f"not valid YAML ({type(e).__name__}: {_first_line(e)})") from None
    if not isinstance(data, dict):
        raise InputFileError(p, "expected a mapping of suite settings (name, scenes, ...)")
    data = _unshare(data)  # YAML aliases share objects: an override must change one place
    for assignment in overrides:
        try:
            apply_override(data, assignment)
        except SuiteError as e:
            raise SuiteError(f"{p}: {e}") from None
    return suite_from_mapping(data, where=str(p))


def _offline_llm(section: dict[str, Any], default_backend: str, where: str) -> dict[str, Any]:
    """``section`` (an llm/vlm mapping) turned into a replay of its own cache file."""
    backend = str(section.get("backend", default_backend))
    if backend == "replay":
        return dict(section)
    cache = section.get("cache_path")
    if not cache:
        raise SuiteError(f"{where}.cache_path: not set, so there are no recorded answers to replay")
    from cognav.reasoning.llm.replay import ReplayCache

    recorded = ReplayCache(Path(cache))
    if not len(recorded):
        raise SuiteError(f"{where}.cache_path: {cache}: no recorded answers (run it live first)")
    model = str(section.get("model") or "")
    if not model:
        models = sorted({e.model for e in recorded.entries() if e.backend == backend})
        if len(models) != 1:
            found = ", ".join(models) or "none"
            raise SuiteError(
                f"{where}.model: {cache} holds {backend} answers of models {found}; set the model"
            )
        model = models[0]
    keep = {k: v for k, v in section.items() if k in ("seed", "cache_path", "log_path")}
    return {**keep, "backend": "replay", "replay_backend": backend, "model": model}


def offline_suite(suite: SuiteConfig) -> SuiteConfig:
    """``suite`` with every LLM/VLM of every variant answered from its recorded replay cache
    (``cognav eval --replay``): no model, server or llama.cpp is needed, and the decisions,
    paths and results are those of the recorded run.

    Raises:
        SuiteError: a variant that uses a model but has no (or an empty) ``cache_path``.
    """
    from cognav.reasoning.llm.config import LLMConfig

    variants: list[AgentSpec] = []
    for i, variant in enumerate(suite.variants):
        where = f"{suite.name}: variants[{i}] ({variant.label})"
        offline = {}
        for key, cfg in variant.models().items():
            section = _offline_llm(cfg.model_dump(mode="json"), cfg.backend, f"{where}.{key}")
            offline[key] = LLMConfig.from_mapping(section, where=f"{where}.{key}")
        variants.append(variant.with_models(offline))
    return suite.model_copy(update={"variants": variants})
