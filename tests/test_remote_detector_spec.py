"""``--detector remote:URL`` and ``detector: {kind: remote, url: ...}`` build the HTTP
detector client through the agent's spec; it needs no ground truth."""

from __future__ import annotations

import pytest

from cognav.agents.specs import BuildContext, RemoteDetectorSpec, spec_from_mapping
from cognav.cli import build_parser, variant_mapping
from cognav.core.errors import CognavError
from cognav.perception.remote import RemoteDetector


def test_a_remote_detector_through_the_spec_and_the_cli_flag() -> None:
    argv = ["run", "--agent", "fbe", "--detector", "remote:http://127.0.0.1:9/detect"]
    argv += ["--scenes", "procedural:0:1", "--episodes", "sample:1", "--out", "x"]
    variant = variant_mapping(build_parser().parse_args(argv))
    assert variant["detector"] == {"kind": "remote", "url": "http://127.0.0.1:9/detect"}
    spec = spec_from_mapping({**variant, "detector": {**variant["detector"], "timeout_s": 2.0}})
    assert isinstance(spec.detector, RemoteDetectorSpec)
    assert spec.detector.timeout_s == 2.0
    detector = spec.detector.build(BuildContext(seed=0, truth=None))  # needs no ground truth
    assert isinstance(detector, RemoteDetector)


def test_remote_detector_settings_are_checked() -> None:
    bad = {"kind": "remote", "url": "http://u:pw@h/d"}
    with pytest.raises(CognavError, match=r"detector\.url: credentials in the URL") as info:
        spec_from_mapping({"agent": "fbe", "detector": bad})
    assert "pw" not in str(info.value)
    with pytest.raises(CognavError, match=r"detector\.url"):
        spec_from_mapping({"agent": "fbe", "detector": {"kind": "remote"}})
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--agent", "fbe", "--detector", "remote:"])
