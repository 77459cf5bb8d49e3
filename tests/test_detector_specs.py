"""The detector of agent specs: a union keyed on ``kind`` (``sim`` | ``gt``), reached through
``--set detector.kind=...``, ``--detector`` and suite variants; an unknown kind is one line."""

from __future__ import annotations

import numpy as np
import pytest

from cognav.agents.specs import (
    BuildContext,
    CogNavSpec,
    FBESpec,
    GTDetectorSpec,
    SimDetectorSpec,
    spec_from_mapping,
)
from cognav.cli import build_parser, main, variant_mapping
from cognav.core.errors import CognavError
from cognav.core.types import Camera, Observation, Pose
from cognav.perception import GTDetector, SimDetector


class _Truth:
    """The part of a world's ground truth detectors read: one sofa in the middle."""

    def __init__(self) -> None:
        self.ids = np.zeros((120, 160), dtype=np.int32)
        self.ids[40:80, 60:100] = 1

    def instance_categories(self) -> dict[int, str]:
        return {1: "sofa"}

    def instance_ids(self) -> np.ndarray:
        return self.ids


def _obs() -> Observation:
    return Observation(
        rgb=np.zeros((120, 160, 3), dtype=np.uint8),
        depth=np.full((120, 160), 2.0, dtype=np.float32),
        pose=Pose(0.0, 0.0, 0.0),
        tilt=0.0,
        collided=False,
        step=0,
        camera=Camera(width=160, height=120),
    )


@pytest.mark.parametrize("agent", ["fbe", "cognav"])
def test_default_detector_is_sim(agent: str) -> None:
    spec = spec_from_mapping({"agent": agent})
    assert isinstance(spec.detector, SimDetectorSpec)  # type: ignore[attr-defined]
    # Without a kind, detector fields still mean the simulated detector's.
    spec = spec_from_mapping({"agent": agent, "detector": {"false_positive_rate": 0.02}})
    assert spec.detector.false_positive_rate == 0.02  # type: ignore[attr-defined]


def test_kind_gt_builds_the_perfect_detector() -> None:
    spec = spec_from_mapping({"agent": "fbe", "detector": {"kind": "gt", "min_area_px": 30}})
    assert isinstance(spec, FBESpec)
    assert isinstance(spec.detector, GTDetectorSpec)
    assert spec.detector.min_area_px == 30
    truth = _Truth()
    agent = spec.build(BuildContext(seed=1, truth=truth))  # type: ignore[arg-type]
    detector = agent.detector  # type: ignore[attr-defined]
    assert isinstance(detector, GTDetector)
    dets = detector.detect(_obs())
    assert [(d.label, d.score) for d in dets] == [("sofa", 1.0)]
    assert np.array_equal(dets[0].mask, truth.ids == 1)
    # The default kind builds the noisy detector; the kind changes the fingerprint.
    sim = spec_from_mapping({"agent": "fbe"})
    assert isinstance(sim.build(BuildContext(truth=truth)).detector, SimDetector)  # type: ignore[arg-type, attr-defined]
    assert sim.fingerprint() != spec.fingerprint()
    cognav = spec_from_mapping({"agent": "cognav", "detector": {"kind": "gt"}})
    assert isinstance(cognav, CogNavSpec) and isinstance(cognav.detector, GTDetectorSpec)
    # Round trip through a dump (suite files, fingerprints, replace()).
    again = spec_from_mapping(spec.model_dump(mode="json"))
    assert isinstance(again.detector, GTDetectorSpec)  # type: ignore[attr-defined]
    assert isinstance(spec.replace(score_threshold=0.5).detector, GTDetectorSpec)


def test_gt_needs_a_world_with_ground_truth() -> None:
    spec = spec_from_mapping({"agent": "fbe", "detector": {"kind": "gt"}})
    with pytest.raises(CognavError, match=r"detector\.kind: the gt detector needs"):
        spec.build(BuildContext(seed=0, truth=None))


@pytest.mark.parametrize(
    ("detector", "message"),
    [
        ({"kind": "yolo"}, "detector.kind: unknown detector kind 'yolo'; use one of sim, gt"),
        (
            {"kind": "gt", "false_positive_rate": 0.1},
            "detector.false_positive_rate: unknown key for a detector of kind 'gt'",
        ),
        ({"p_max": 3}, "detector.p_max: must be <= 1 (got 3)"),
        ({"kind": "gt", "min_area_px": -1}, "detector.min_area_px: must be > 0 (got -1)"),
        ("sim", "detector: must be a mapping with a 'kind' (got 'sim')"),
    ],
)
def test_bad_detector_is_one_line(detector: object, message: str) -> None:
    with pytest.raises(CognavError) as info:
        spec_from_mapping({"agent": "fbe", "detector": detector})
    text = str(info.value)
    assert "\n" not in text
    assert message in text


def _args(*argv: str) -> object:
    return build_parser().parse_args(
        ["run", "--scenes", "procedural:1:1", "--episodes", "sample:1", "--out", "x", *argv]
    )


def test_cli_detector_flag_and_set() -> None:
    assert variant_mapping(_args("--agent", "fbe", "--detector", "gt"))["detector"] == {  # type: ignore[arg-type]
        "kind": "gt"
    }
    assert "detector" not in variant_mapping(_args("--agent", "fbe"))  # type: ignore[arg-type]
    via_set = variant_mapping(_args("--agent", "fbe", "--set", "detector.kind=gt"))  # type: ignore[arg-type]
    assert via_set["detector"] == {"kind": "gt"}
    # --set refines the flag's detector, through the same spec.
    both = variant_mapping(
        _args("--agent", "fbe", "--detector", "gt", "--set", "detector.min_area_px=20")  # type: ignore[arg-type]
    )
    assert both["detector"] == {"kind": "gt", "min_area_px": 20}


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _exit_code(argv: list[str]) -> int:
    """``main``'s exit status, whether argparse exits or ``main`` returns."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def test_cli_unknown_detector_is_exit_2_and_one_line(
    tmp_path: object, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["run", "--agent", "fbe", "--scenes", "procedural:1:1", "--episodes", "sample:1"]
    base += ["--out", str(tmp_path)]
    assert _exit_code([*base, "--detector", "yolo"]) == 2
    assert "yolo" in _error_line(capsys)
    assert main([*base, "--set", "detector.kind=yolo"]) == 2
    assert "detector.kind: unknown detector kind 'yolo'" in _error_line(capsys)
    assert main([*base, "--detector", "gt", "--set", "detector.p_max=0.5"]) == 2
    assert "detector.p_max: unknown key" in _error_line(capsys)
