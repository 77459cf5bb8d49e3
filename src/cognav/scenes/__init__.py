"""Scenes: one representation for every source, the procedural generator and importers.

* :mod:`cognav.scenes.scene` — :class:`Scene`, :class:`ObjectInstance`, :class:`Room`;
* :mod:`cognav.scenes.procedural` — :func:`generate_house` (seeded);
* :mod:`cognav.scenes.semexp` — SemExp/Gibson semantic maps (``*.pbz2``);
* :mod:`cognav.scenes.procthor` — ProcTHOR house JSON with its asset database;
* :mod:`cognav.scenes.spec` — scene SPEC strings for the CLI.
"""

from cognav.scenes.scene import ObjectInstance, Room, Scene
from cognav.scenes.spec import load_scenes

__all__ = ["ObjectInstance", "Room", "Scene", "load_scenes"]
