"""One validation system for component configs: :class:`Config`, a frozen pydantic model.

Every component config (occupancy map, instance fusion, relations, cognitive map, planner,
simulated detector, agents) derives from :class:`Config`:

* unknown keys are refused (``extra="forbid"``), instances are immutable (``frozen=True``)
  and hashable when all their fields are;
* a bad value raises :class:`ConfigError` (a :class:`~cognav.core.errors.CognavError`, so
  the CLI prints it as one line) whose message names the field by its full dotted path from
  the config's section, with the offending value, e.g.
  ``planner.turn_angle: must be > 0 (got -1)`` or
  ``cognitive_map.occupancy.size: must be >= 8 (got 4)``; list indices read ``[i]``;
* numbers are not coerced from strings or booleans, and integers are not taken from floats
  (``size: 480.0`` is refused; ``turn_angle: 30`` is the float ``30.0``); lists are taken
  for tuple fields (YAML has no tuples) and stored as tuples; nested configs are built from
  mappings;
* :meth:`Config.from_mapping` builds a config from parsed YAML, :meth:`Config.replace`
  returns a validated copy with some fields changed.

:func:`one_line` turns any pydantic :class:`~pydantic.ValidationError` into such a message, for
specs that nest these configs.
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Self, get_args, get_origin

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator

from cognav.core.errors import CognavError

__all__ = [
    "Config",
    "ConfigError",
    "FieldProblem",
    "dataclass_from_mapping",
    "key_path",
    "one_line",
]

#: Longest ``repr`` of an offending value quoted in a message (characters).
_MAX_REPR = 60


class ConfigError(CognavError, ValueError):
    """A config value that is out of range, of the wrong type, or an unknown key.

    The message is one line that starts with the field's dotted path, e.g.
    ``"planner.turn_angle: must be > 0 (got -1)"``. It is a :class:`ValueError` too, so a
    pydantic validator that builds a config reports it as a field error of its own model.
    """


def _short_repr(value: object) -> str:
    text = repr(value)
    return text if len(text) <= _MAX_REPR else text[: _MAX_REPR - 3] + "..."


def key_path(*keys: object) -> str:
    """The path suffix of mapping keys / list indices: ``("sofa", "bed")`` -> ``.sofa.bed``,
    ``(1,)`` -> ``[1]``, a key that is not an identifier -> ``['a b']``."""
    out = ""
    for key in keys:
        if isinstance(key, int) and not isinstance(key, bool):
            out += f"[{key}]"
        elif isinstance(key, str) and key.isidentifier():
            out += f".{key}"
        else:
            out += f"[{key!r}]"
    return out


def _join(where: str, loc: tuple[int | str, ...]) -> str:
    """``("occupancy", "size")`` -> ``where.occupancy.size``; ints -> ``[i]``; pydantic's
    ``[key]`` marker (an invalid mapping key, named by the item before it) is dropped."""
    out = where + key_path(*(item for item in loc if item != "[key]"))
    return out[1:] if out.startswith(".") else out


def _model_at(model: type[BaseModel] | None, loc: tuple[int | str, ...]) -> type[BaseModel] | None:
    """The (nested) model class that ``loc`` leads to inside ``model``, if it is one."""
    for item in loc:
        if model is None or not isinstance(item, str) or item not in model.model_fields:
            return None
        model = _model_class(model.model_fields[item].annotation)
    return model


def _model_class(annotation: object) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) in (typing.Union, types.UnionType):
        for arg in get_args(annotation):
            found = _model_class(arg)
            if found is not None:
                return found
    return None


def _problem(error: Mapping[str, Any]) -> str:
    """The short problem text of one pydantic error (without the value)."""
    kind = str(error["type"])
    ctx: Mapping[str, Any] = error.get("ctx") or {}
    bounds = {
        "greater_than": ">",
        "greater_than_equal": ">=",
        "less_than": "<",
        "less_than_equal": "<=",
    }
    if kind in bounds:
        key = {">": "gt", ">=": "ge", "<": "lt", "<=": "le"}[bounds[kind]]
        bound = ctx.get(key)
        if isinstance(bound, float) and bound.is_integer():
            bound = int(bound)
        return f"must be {bounds[kind]} {bound}"
    simple = {
        "extra_forbidden": "unknown key",
        "missing": "missing",
        "finite_number": "must be a finite number",
        "int_type": "must be an integer",
        "int_parsing": "must be an integer",
        "int_from_float": "must be an integer",
        "float_type": "must be a number",
        "float_parsing": "must be a number",
        "bool_type": "must be true or false",
        "bool_parsing": "must be true or false",
        "string_type": "must be a string",
        "tuple_type": "must be a list",
        "list_type": "must be a list",
        "dict_type": "must be a mapping",
        "model_type": "must be a mapping",
        "model_attributes_type": "must be a mapping",
    }
    if kind in simple:
        return simple[kind]
    if kind == "too_short":
        return f"must have at least {ctx.get('min_length')} items"
    if kind == "too_long":
        return f"must have at most {ctx.get('max_length')} items"
    if kind == "is_instance_of":
        return f"must be a {ctx.get('class', 'config')} or a mapping"
    if kind in ("dataclass_type", "dataclass_exact_type"):
        return f"must be a {ctx.get('class_name', 'config')} or a mapping"
    msg = str(error.get("msg", kind))
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            return msg[len(prefix) :]
    return msg[0].lower() + msg[1:] if msg else kind


def one_line(
    exc: ValidationError, where: str, *, model: type[BaseModel] | None = None, index: int = 0
) -> str:
    """One line naming the ``index``-th (first) error of ``exc``: ``where.dotted.path: problem
    (got value)``.

    ``where``: the prefix of every path (a config's section, e.g. ``"planner"``, or the key it
    sits under in a larger spec; may be empty). ``model``: the model that was validated; with
    it, an unknown key suggests the closest known one. Custom validator messages carry their
    own values and are kept as they are.
    """
    errors = exc.errors(include_url=False)
    if not errors:
        return f"{where}: invalid value"
    err = errors[min(index, len(errors) - 1)]
    loc = tuple(err["loc"])
    path = _join(where, loc) or "config"
    problem = _problem(err)
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, FieldProblem):
        return f"{path}{cause.subpath}: {cause.problem}"
    kind = err["type"]
    if kind == "extra_forbidden":
        parent = _model_at(model, loc[:-1])
        if parent is not None and loc and isinstance(loc[-1], str):
            close = difflib.get_close_matches(loc[-1], list(parent.model_fields), n=1)
            if close:
                problem += f" (did you mean {close[0]!r}?)"
        return f"{path}: {problem}"
    if kind in ("missing", "value_error", "assertion_error"):
        return f"{path}: {problem}"
    return f"{path}: {problem} (got {_short_repr(err.get('input'))})"


# --------------------------------------------------------------------- strict scalar check


def _is_number(value: object) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


class FieldProblem(ValueError):
    """Raised by a validator for a problem at ``subpath`` inside its field (see
    :func:`key_path`: ``"[1]"``, ``".sofa"``); :func:`one_line` appends the sub-path to the
    field's path and keeps ``problem`` (which should quote the offending value) as it is."""

    def __init__(self, subpath: str, problem: str) -> None:
        super().__init__(f"{subpath} {problem}" if subpath else problem)
        self.subpath = subpath
        self.problem = problem


def _scalar_problem(annotation: object, value: object) -> tuple[str, str] | None:
    """Why ``value`` does not fit ``annotation`` without coercion, as ``(subpath, problem)``
    (None: it may). Only ints, floats and bools are checked, through tuples, mappings and
    optionals; pydantic checks everything else."""
    if annotation is bool:
        ok = isinstance(value, bool | np.bool_)
        return None if ok else ("", f"must be true or false (got {_short_repr(value)})")
    if annotation is int:
        ok = _is_number(value) and isinstance(value, int | np.integer)
        return None if ok else ("", f"must be an integer (got {_short_repr(value)})")
    if annotation is float:
        ok = _is_number(value)
        return None if ok else ("", f"must be a number (got {_short_repr(value)})")
    origin = get_origin(annotation)
    args = get_args(annotation)
    if origin is Annotated:
        return _scalar_problem(args[0], value)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return None
        options = [a for a in args if a is not type(None)]
        return _scalar_problem(options[0], value) if len(options) == 1 else None
    if origin is tuple and isinstance(value, list | tuple):
        if len(args) == 2 and args[1] is Ellipsis:
            items = [args[0]] * len(value)
        elif len(args) == len(value):
            items = list(args)
        else:
            return None  # pydantic names the length
        for i, (ann, v) in enumerate(zip(items, value, strict=True)):
            found = _scalar_problem(ann, v)
            if found is not None:
                return key_path(i) + found[0], found[1]
        return None
    if isinstance(origin, type) and issubclass(origin, Mapping) and isinstance(value, Mapping):
        if len(args) != 2:
            return None
        for k, v in value.items():
            for ann, item in ((args[0], k), (args[1], v)):
                found = _scalar_problem(ann, item)
                if found is not None:
                    return key_path(k) + found[0], found[1]
        return None
    return None


def dataclass_from_mapping(kind: type[object], value: object) -> object:
    """For a ``mode="before"`` validator of a field typed as a plain (dataclass) config:
    build ``kind(**value)`` from a mapping; anything else (and anything for a pydantic
    ``kind``) is returned unchanged, for pydantic to judge.

    Raises:
        FieldProblem: for an unknown key, or with the sub-path and problem of a
            ``CognavError`` / ``ValueError`` whose message reads ``"Kind.field: problem"``.
    """
    if not isinstance(value, Mapping) or issubclass(kind, BaseModel):
        return value  # a pydantic model validates a mapping itself, with full paths
    if not all(isinstance(k, str) for k in value):
        raise FieldProblem("", f"keys must be strings (got {_short_repr(value)})")
    try:
        return kind(**value)
    except TypeError as exc:
        m = re.search(r"unexpected keyword argument '([^']+)'", str(exc))
        if m is None:
            raise FieldProblem("", str(exc)) from None
        raise FieldProblem(key_path(m.group(1)), "unknown key") from None
    except (CognavError, ValueError) as exc:
        msg = str(exc)
        name, sep, problem = msg.removeprefix(f"{kind.__name__}.").partition(": ")
        if msg.startswith(f"{kind.__name__}.") and sep and name.isidentifier():
            raise FieldProblem(key_path(name), problem) from None
        raise FieldProblem("", msg) from None


# ------------------------------------------------------------------------------ the base


class Config(BaseModel):
    """Base of the component configs (see the module docstring).

    Subclasses set ``_section`` (the prefix of their error messages, e.g. ``"planner"``),
    declare fields with pydantic constraints (``Field(gt=0)``...) and validators, and keep
    their methods and properties.

    Raises:
        ConfigError: from the constructor, for an unknown key, a wrong type or a bad value.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: Prefix of the dotted paths in error messages.
    _section: ClassVar[str] = "config"

    def __init__(self, /, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            cls = type(self)
            raise ConfigError(one_line(exc, cls._section, model=cls)) from None

    # Mark the override as pydantic's own constructor: a nested config (or ``model_validate``)
    # is then validated in one pass by the outer model, whose error keeps the full dotted
    # path, instead of through this ``__init__`` (whose ConfigError pydantic would re-wrap).
    __init__.__pydantic_base_init__ = True  # type: ignore[attr-defined]

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None, where: str | None = None) -> Self:
        """Build the config from a (parsed YAML) mapping; nested mappings build nested
        configs, lists fill tuple fields. ``None`` gives the defaults.

        ``where``: the prefix of error paths (default: the class's section).

        Raises:
            ConfigError: naming the dotted key, for anything that does not validate.
        """
        prefix = cls._section if where is None else where
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ConfigError(f"{prefix or 'config'}: must be a mapping (got {_short_repr(data)})")
        try:
            return cls.model_validate(dict(data))
        except ValidationError as exc:
            raise ConfigError(one_line(exc, prefix, model=cls)) from None

    def replace(self, **changes: Any) -> Self:
        """A copy with ``changes`` applied, validated like a new construction (unlike
        :meth:`model_copy`). A nested config given as a mapping is built anew from it (its
        other fields take their defaults, not this config's values).

        Raises:
            ConfigError: for an unknown key or a bad value.
        """
        data = {name: getattr(self, name) for name in type(self).model_fields}
        data.update(changes)
        return type(self)(**data)

    @field_validator("*", mode="before")
    @classmethod
    def _no_coercion(cls, value: Any, info: ValidationInfo) -> Any:
        """Refuse numbers given as strings or booleans, floats for integers and non-booleans
        for booleans (pydantic's lax mode would convert them)."""
        name = info.field_name
        if name is None or name not in cls.model_fields:
            return value
        field = cls.model_fields[name]
        found = _scalar_problem(field.annotation, value)
        if found is not None:
            raise FieldProblem(*found)
        return value
