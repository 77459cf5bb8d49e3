"""Object categories: the six ObjectNav goals, context categories, aliases and colours.

Names are lower-case with underscores. Other datasets' names (Gibson/SemExp ``couch``,
``potted plant``, ``tv``; HM3D ``tv_monitor``) resolve through :func:`canonical_category`.
"""

from __future__ import annotations

import colorsys
import zlib

from cognav.core.errors import UnknownCategoryError

#: The six HM3D ObjectNav goal categories.
GOAL_CATEGORIES: tuple[str, ...] = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")

#: Context categories (not goals) that scenes may contain.
CONTEXT_CATEGORIES: tuple[str, ...] = (
    "sink",
    "bathtub",
    "shower",
    "nightstand",
    "wardrobe",
    "oven",
    "refrigerator",
    "counter",
    "dining_table",
    "table",
    "desk",
    "bookshelf",
    "cabinet",
    "fireplace",
    "picture",
    "lamp",
    "stool",
    "tv_stand",
    "dresser",
    "vase",
    "book",
    "clock",
    "cup",
    "bottle",
    "towel",
    "mirror",
    "washing_machine",
    "microwave",
    "laptop",
    "shelf",
)

ALL_CATEGORIES: tuple[str, ...] = GOAL_CATEGORIES + CONTEXT_CATEGORIES

#: Goal categories that rest on the floor or on furniture and are never hung on a wall: a
#: detection of one whose surface goes on straight down beneath it is a patch of wall
#: (:mod:`cognav.mapping.support`). A screen may be wall-mounted: ``tv_monitor`` is not here.
RESTING_CATEGORIES: frozenset[str] = frozenset({"chair", "sofa", "bed", "toilet", "plant"})

#: Context categories that stand on the floor and are not wall-mounted (a sink, a cabinet,
#: a shelf, a microwave or an oven may be): the same judgement applies to them when they
#: lead Contextual Search (``policy.context_hanging``).
RESTING_CONTEXT: frozenset[str] = frozenset(
    {
        "bathtub", "nightstand", "wardrobe", "refrigerator", "counter", "dining_table",
        "table", "desk", "stool", "tv_stand", "dresser", "washing_machine",
    }
)  # fmt: skip

#: Every category the hanging judgement applies to: :data:`RESTING_CATEGORIES` and
#: :data:`RESTING_CONTEXT`.
RESTING_ANY: frozenset[str] = RESTING_CATEGORIES | RESTING_CONTEXT

_ALIASES: dict[str, str] = {
    "couch": "sofa",
    "potted plant": "plant",
    "potted_plant": "plant",
    "houseplant": "plant",
    "tv": "tv_monitor",
    "tv monitor": "tv_monitor",
    "television": "tv_monitor",
    "monitor": "tv_monitor",
    "dining table": "dining_table",
    "dining-table": "dining_table",
    "fridge": "refrigerator",
    "tv stand": "tv_stand",
    "washing machine": "washing_machine",
}

#: Room types the generator and importers use.
ROOM_TYPES: tuple[str, ...] = (
    "bedroom",
    "bathroom",
    "kitchen",
    "living_room",
    "dining_room",
    "office",
    "hallway",
)


def canonical_category(name: str) -> str:
    """The canonical cognav name of a category (``"couch"`` -> ``"sofa"``).

    Raises:
        UnknownCategoryError: if the name is not a known category or alias.
    """
    key = name.strip().lower()
    key = _ALIASES.get(key, key)
    key = key.replace(" ", "_").replace("-", "_")
    key = _ALIASES.get(key, key)
    if key not in ALL_CATEGORIES:
        shown = name if len(name) <= 60 else name[:57] + "..."
        raise UnknownCategoryError(
            f"unknown object category {shown!r}; goal categories are {', '.join(GOAL_CATEGORIES)}"
        )
    return key


def category_colour(category: str) -> tuple[int, int, int]:
    """A stable RGB colour (0-255) for a category: distinct hues, mid saturation."""
    try:
        idx = ALL_CATEGORIES.index(category)
    except ValueError:
        idx = zlib.crc32(category.encode()) % 97
    hue = (idx * 0.61803398875) % 1.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.55, 0.85)
    return (int(r * 255), int(g * 255), int(b * 255))
