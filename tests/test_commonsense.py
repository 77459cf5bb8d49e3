"""Commonsense scoring: PMI maths, softmax, caching, the cache file, the prior fallback."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import pytest

from cognav.core.errors import CognavError, InputFileError
from cognav.reasoning.commonsense import (
    CommonsenseScorer,
    PriorScorer,
    ScoringClient,
    ScoringUnavailable,
    indefinite,
    load_room_benchmark,
    render_name,
    room_accuracy,
    softmax,
)
from cognav.scenes.categories import ROOM_TYPES


class FakeScorer:
    """Deterministic log-probs from a table keyed by (prompt, continuation); -10 otherwise."""

    backend = "fake"
    model = "table"

    def __init__(self, table: dict[tuple[str, str], float]) -> None:
        self.table = table
        self.requests: list[tuple[str, list[str]]] = []

    def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
        self.requests.append((prompt, list(continuations)))
        return [self.table.get((prompt, c), -10.0) for c in continuations]


ROOM_Q = "The {} is usually found in the"
ONE = (ROOM_Q.replace("{}", "{target}"),)  # a single room template for the table


def room_table() -> dict[tuple[str, str], float]:
    # The neutral "item" prefers kitchen strongly (a frequency prior); raw toilet scores also
    # prefer kitchen, but relative to the prior the bathroom wins.
    return {
        (ROOM_Q.format("item"), " kitchen."): -2.0,
        (ROOM_Q.format("item"), " bathroom."): -6.0,
        (ROOM_Q.format("item"), " living room."): -7.0,
        (ROOM_Q.format("toilet"), " kitchen."): -2.5,
        (ROOM_Q.format("toilet"), " bathroom."): -3.0,
        (ROOM_Q.format("toilet"), " living room."): -9.0,
        (ROOM_Q.format("sofa"), " kitchen."): -4.0,
        (ROOM_Q.format("sofa"), " bathroom."): -9.0,
        (ROOM_Q.format("sofa"), " living room."): -3.0,
    }


ROOMS = ("kitchen", "bathroom", "living_room")


def test_render_and_article() -> None:
    assert render_name("living_room") == "living room"
    assert render_name("tv_monitor") == "television"
    assert indefinite("oven") == "an oven"
    assert indefinite("bed") == "a bed"


def test_softmax_sums_to_one_and_is_stable() -> None:
    p = softmax({"a": 1000.0, "b": 999.0, "c": -5.0})
    assert math.isclose(sum(p.values()), 1.0)
    assert math.isclose(p["a"] / p["b"], math.e)
    assert softmax({}) == {}
    hot = softmax({"a": 1.0, "b": 0.0}, temperature=10.0)
    assert 0.5 < hot["a"] < 0.55
    with pytest.raises(CognavError):
        softmax({"a": 1.0}, temperature=0.0)


def test_room_pmi_is_statement_minus_neutral() -> None:
    fake = FakeScorer(room_table())
    assert isinstance(fake, ScoringClient)
    scorer = CommonsenseScorer(fake, room_templates=ONE)
    pmi = scorer.room_pmi("toilet", ROOMS)
    assert pmi == pytest.approx({"kitchen": -0.5, "bathroom": 3.0, "living_room": -2.0})
    raw = scorer.room_logprobs("toilet", ROOMS)
    assert max(raw, key=lambda r: raw[r]) == "kitchen"  # raw likelihood is fooled
    probs = scorer.room_likelihoods("toilet", ROOMS)
    assert max(probs, key=lambda r: probs[r]) == "bathroom"
    assert math.isclose(sum(probs.values()), 1.0)
    expected = softmax({"kitchen": -0.5, "bathroom": 3.0, "living_room": -2.0})
    assert probs == pytest.approx(expected)
    assert scorer.room_likelihoods("toilet", ROOMS, calibrated=False) == pytest.approx(softmax(raw))


def test_room_pmi_is_the_mean_over_templates() -> None:
    table = room_table()
    # A second template whose neutral baseline is flat: PMI = raw score + 4.
    for room in (" kitchen.", " bathroom.", " living room."):
        table[("Where is an item? In the", room)] = -4.0
    table[("Where is a toilet? In the", " kitchen.")] = -6.0
    table[("Where is a toilet? In the", " bathroom.")] = -1.0
    templates = (*ONE, "Where is {a_target}? In the")
    scorer = CommonsenseScorer(FakeScorer(table), room_templates=templates)
    pmi = scorer.room_pmi("toilet", ROOMS)
    # template 1: (-0.5, 3.0, -2.0); template 2: (-2.0, 3.0, -6.0)
    assert pmi == pytest.approx({"kitchen": -1.25, "bathroom": 3.0, "living_room": -4.0})
    with pytest.raises(CognavError, match="bad room template"):
        CommonsenseScorer(FakeScorer({}), room_templates=("The {thing} is in the",))
    with pytest.raises(CognavError, match="empty"):
        CommonsenseScorer(FakeScorer({}), room_templates=())


def test_room_from_objects_sums_pmis() -> None:
    scorer = CommonsenseScorer(FakeScorer(room_table()), room_templates=ONE)
    toilet = scorer.room_pmi("toilet", ROOMS)
    sofa = scorer.room_pmi("sofa", ROOMS)
    probs = scorer.room_from_objects(["toilet", "sofa"], ROOMS)
    assert probs == pytest.approx(softmax({r: toilet[r] + sofa[r] for r in ROOMS}))
    uniform = scorer.room_from_objects([], ROOMS)
    assert uniform == pytest.approx(dict.fromkeys(ROOMS, 1.0 / 3.0))


def test_relatedness_is_calibrated_by_the_neutral_item() -> None:
    cont = " a bed."
    fake = FakeScorer(
        {
            ("A nightstand is usually found near", cont): -2.0,
            ("An oven is usually found near", cont): -9.0,
            ("An item is usually found near", cont): -5.0,
        }
    )
    scorer = CommonsenseScorer(fake, relatedness_mode="statement")
    assert scorer.relatedness("nightstand", "bed") == pytest.approx(3.0)
    assert scorer.statement_relatedness("oven", "bed") == pytest.approx(-4.0)
    many = scorer.relatedness_many(["nightstand", "oven"], "bed")
    assert many == pytest.approx({"nightstand": 3.0, "oven": -4.0})
    with pytest.raises(CognavError, match="relatedness_mode"):
        CommonsenseScorer(fake, relatedness_mode="vibes")  # type: ignore[arg-type]


def test_colocation_from_room_distributions() -> None:
    rooms = list(ROOM_TYPES)
    table: dict[tuple[str, str], float] = {}
    for subject, home in (("toilet", "bathroom"), ("bathtub", "bathroom"), ("sofa", "kitchen")):
        for room in rooms:
            table[(ROOM_Q.format(subject), f" {render_name(room)}.")] = (
                0.0 if room == home else -5.0
            )
    scorer = CommonsenseScorer(FakeScorer(table), room_templates=ONE)
    p_toilet = scorer.room_likelihoods("toilet")
    p_sofa = scorer.room_likelihoods("sofa")
    expected = math.log(7 * sum(p_toilet[r] * p_sofa[r] for r in rooms))
    assert scorer.colocation("toilet", "sofa") == pytest.approx(expected)
    assert (
        scorer.relatedness("bathtub", "toilet") > 1.0 > 0.0 > scorer.relatedness("sofa", "toilet")
    )
    assert scorer.colocation("toilet", "bathtub") == pytest.approx(
        scorer.colocation("bathtub", "toilet")
    )
    # Unknown to the table: every room at -10, the same as the neutral item -> independent.
    assert scorer.relatedness_many(["spaceship"], "toilet")["spaceship"] == pytest.approx(0.0)


def test_second_query_makes_no_client_call() -> None:
    fake = FakeScorer(room_table())
    scorer = CommonsenseScorer(fake, room_templates=ONE)
    first = scorer.room_likelihoods("toilet", ROOMS)
    n = len(fake.requests)
    assert n == 2  # the statement and its neutral baseline, one call each
    assert scorer.room_likelihoods("toilet", ROOMS) == first
    assert scorer.room_pmi("toilet", ROOMS[:2]) == pytest.approx({"kitchen": -0.5, "bathroom": 3.0})
    assert len(fake.requests) == n
    # A new room asks only for the missing continuations, the neutral one included.
    scorer.room_pmi("toilet", (*ROOMS, "office"))
    assert fake.requests[n:] == [
        (ROOM_Q.format("toilet"), [" office."]),
        (ROOM_Q.format("item"), [" office."]),
    ]
    assert scorer.hits > 0


def test_file_cache_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "commonsense.json"
    fake = FakeScorer(room_table())
    first = CommonsenseScorer(fake, cache_path=path, room_templates=ONE).room_likelihoods(
        "sofa", ROOMS
    )
    assert path.is_file()
    data = json.loads(path.read_text())
    assert data["format"] == "cognav-commonsense-cache"
    assert "fake/table" in data["entries"]

    fresh = FakeScorer({})  # would answer differently: it must not be asked
    again = CommonsenseScorer(fresh, cache_path=path, room_templates=ONE).room_likelihoods(
        "sofa", ROOMS
    )
    assert again == first
    assert fresh.requests == []

    other = FakeScorer({})
    other.model = "another"
    CommonsenseScorer(other, cache_path=path, room_templates=ONE).room_pmi("sofa", ROOMS)
    assert len(other.requests) == 2  # entries are per backend/model


def test_table_scorer_with_fallback(tmp_path: Path) -> None:
    path = tmp_path / "table.json"
    fake = FakeScorer(room_table())
    expected = CommonsenseScorer(fake, cache_path=path, room_templates=ONE).room_pmi(
        "toilet", ROOMS
    )

    prior = PriorScorer()
    table = CommonsenseScorer.from_table(path, client=None, fallback=prior, room_templates=ONE)
    assert table.room_pmi("toilet", ROOMS) == expected  # from the table, bit for bit
    assert table.room_pmi("Toilet ", ROOMS) == expected  # canonical category name
    assert table.fallback_queries == 0
    assert table.room_pmi("bed", ROOMS) == prior.room_pmi("bed", ROOMS)  # not in the table
    assert table.fallback_queries == 1
    assert table.relatedness("bed", "nightstand") == pytest.approx(
        prior.colocation("bed", "nightstand")
    )
    bare = CommonsenseScorer.from_table(path, client=None, room_templates=ONE)
    with pytest.raises(ScoringUnavailable, match="bed"):
        bare.room_pmi("bed", ROOMS)
    before = path.stat().st_mtime_ns
    CommonsenseScorer.from_table(path, client=FakeScorer({}), room_templates=ONE).room_pmi(
        "bed", ROOMS
    )
    assert path.stat().st_mtime_ns == before
    with pytest.raises(InputFileError, match="not found"):
        CommonsenseScorer.from_table(tmp_path / "none.json")


@pytest.mark.parametrize(
    "content",
    ["not json", json.dumps({"format": "x"}), json.dumps({"format": "cognav-commonsense-cache"})],
)
def test_corrupt_cache_file_is_an_input_error(tmp_path: Path, content: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(InputFileError, match="bad.json"):
        CommonsenseScorer(FakeScorer({}), cache_path=path)


def test_wrong_number_of_scores_is_an_error() -> None:
    class Broken(FakeScorer):
        def score(self, prompt: str, continuations: Sequence[str]) -> list[float]:
            return [0.0]

    with pytest.raises(CognavError, match="2 continuations|3 continuations"):
        CommonsenseScorer(Broken({})).room_pmi("sofa", ROOMS)


def test_prior_scorer_interface() -> None:
    prior = PriorScorer()
    probs = prior.room_likelihoods("toilet")
    assert set(probs) == set(ROOM_TYPES)
    assert math.isclose(sum(probs.values()), 1.0)
    assert max(probs, key=lambda r: probs[r]) == "bathroom"
    assert max(prior.room_pmi("couch"), key=lambda r: prior.room_pmi("couch")[r]) == ("living_room")
    # Unknown names are uniform (zero PMI), not errors.
    assert all(v == pytest.approx(0.0) for v in prior.room_pmi("spaceship").values())
    assert prior.relatedness("nightstand", "bed") > 0.5 > prior.relatedness("oven", "bed")
    assert prior.relatedness("bed", "nightstand") == prior.relatedness("nightstand", "bed")
    rooms = prior.room_from_objects(["oven", "refrigerator", "sink"])
    assert max(rooms, key=lambda r: rooms[r]) == "kitchen"
    assert prior.room_from_objects(["bed", "nightstand"], ["bedroom", "kitchen"])["bedroom"] > 0.9


def test_packaged_benchmark_and_accuracy() -> None:
    bench = load_room_benchmark()
    assert len(bench.pairs) >= 25
    assert set(bench.rooms) == set(ROOM_TYPES)
    acc, rows = room_accuracy(PriorScorer().room_pmi, bench)
    assert acc >= 0.9
    assert len(rows) == len(bench.pairs)


def test_bad_benchmark_file_names_the_field(tmp_path: Path) -> None:
    path = tmp_path / "bench.json"
    path.write_text(json.dumps({"rooms": ["kitchen"], "pairs": [["oven", "garage"]]}))
    with pytest.raises(InputFileError, match=r"bench.json: pairs\[0\]"):
        load_room_benchmark(path)
    with pytest.raises(InputFileError, match="missing.json"):
        load_room_benchmark(tmp_path / "missing.json")


def test_shipped_gemma_table_covers_every_category() -> None:
    from importlib import resources

    from cognav.scenes.categories import ALL_CATEGORIES

    table_file = resources.files("cognav.reasoning").joinpath("data", "gemma_pmi_cache.json")
    if not table_file.is_file():
        pytest.skip("gemma_pmi_cache.json is not shipped in this checkout")
    table = CommonsenseScorer.from_table(str(table_file), client=None)
    for category in ALL_CATEGORIES:
        probs = table.room_likelihoods(category)
        assert math.isclose(sum(probs.values()), 1.0)
    assert table.client_calls == 0 and table.fallback_queries == 0
    acc, _ = room_accuracy(table.room_pmi, load_room_benchmark())
    assert acc >= 0.85
    best = table.room_likelihoods("toilet")
    assert max(best, key=lambda r: best[r]) == "bathroom"
    near = table.relatedness_many(["nightstand", "oven"], "bed")
    assert near["nightstand"] > near["oven"]
