"""Scene SPEC strings: ``procedural:SEED:COUNT``, ``semexp:FILE.pbz2``, ``procthor:DIR``.

A FILE or DIR written ``data:REL`` lies in cognav's data directory (``$COGNAV_DATA``, see
:mod:`cognav.data`), e.g. ``semexp:data:semexp-gibson/train/train_info.pbz2`` or
``procthor:data:procthor`` (the five ProcTHOR houses, ``cognav data fetch procthor``); a
missing one is a one-line error naming ``cognav data fetch``."""

from __future__ import annotations

import re

from cognav.core.errors import SpecError
from cognav.data import DATA_PREFIX, data_path, resolve_data_path
from cognav.scenes.scene import Scene

SCENE_SPEC_HELP = "procedural:SEED:COUNT, semexp:FILE.pbz2 or procthor:DIR"


def load_scenes(spec: str) -> list[Scene]:
    """Load every scene a SPEC names.

    Raises:
        SpecError: for a SPEC that is not one of the three forms.
        InputFileError: for a file that is missing or corrupt.
    """
    kind, _, rest = spec.partition(":")
    shown = spec if len(spec) <= 80 else spec[:77] + "..."  # messages stay one short line
    if kind == "procedural":
        from cognav.scenes.procedural import generate_house

        parts = rest.split(":")
        # ASCII digits only ("²" passes str.isdigit but not int()), at most 18 of them
        if len(parts) != 2 or not all(re.fullmatch(r"\s*-?[0-9]{1,18}\s*", p) for p in parts):
            raise SpecError(f"scene spec {shown!r}: expected procedural:SEED:COUNT (integers)")
        seed, count = int(parts[0]), int(parts[1])
        if count < 1:
            raise SpecError(f"scene spec {shown!r}: COUNT must be at least 1")
        return [generate_house(seed + i) for i in range(count)]
    if kind == "semexp" and rest:
        from cognav.scenes.semexp import load_semexp

        return load_semexp(resolve_data_path(rest))
    if kind == "procthor" and rest:
        from cognav.scenes.procthor import load_procthor_dir

        folder = resolve_data_path(rest)
        if rest.startswith(DATA_PREFIX):  # a part fetched (--only): name the fetch command
            data_path(f"{rest[len(DATA_PREFIX) :].rstrip('/')}/asset-database.json")
        return load_procthor_dir(folder)
    raise SpecError(f"unknown scene spec {shown!r}; expected {SCENE_SPEC_HELP}")
