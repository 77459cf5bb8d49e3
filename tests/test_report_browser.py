"""The HTML report in headless Chromium: the page loads and its script builds the viewer,
the step slider swaps the frame, and a screenshot is not blank.

Needs ``/usr/bin/chromium`` (Debian package ``chromium``, installed by ``.ci/run``); the
test is skipped without it. Chromium runs with a fresh profile and every background
service off, so that it never waits on the (closed) network.
"""

from __future__ import annotations

import os
import signal
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from test_report import make_results_dir

from cognav.report import build_report

CHROMIUM = Path("/usr/bin/chromium")
TIMEOUT_S = 60

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason="headless browser test needs /usr/bin/chromium (apt-get install chromium)",
)


def _chromium(profile: Path, url: str, *extra: str) -> str:
    """Run headless Chromium on ``url``; return its stdout. Killed (whole process group)
    after :data:`TIMEOUT_S` seconds."""
    cmd = [
        str(CHROMIUM),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-extensions",
        "--disable-default-apps",
        "--no-first-run",
        "--no-default-browser-check",
        "--disable-quic",
        "--mute-audio",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=3000",
        *extra,
        url,
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        out, err = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"chromium did not finish within {TIMEOUT_S} s on {url}")
    assert proc.returncode == 0, f"chromium exited with {proc.returncode}: {err[-2000:]}"
    return out


class _ById(HTMLParser):
    """Attributes and text (their descendants' included) of the elements that have an id."""

    def __init__(self) -> None:
        super().__init__()
        self.attrs: dict[str, dict[str, str]] = {}
        self.text: dict[str, str] = {}
        self._open: list[str | None] = []
        self.options = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        if tag == "option":
            self.options += 1
        ident = a.get("id")
        if ident:
            self.attrs[ident] = a
            self.text.setdefault(ident, "")
        if tag not in ("img", "input", "br", "meta", "link"):
            self._open.append(ident)

    def handle_endtag(self, tag: str) -> None:
        if self._open and tag not in ("img", "input", "br", "meta", "link"):
            self._open.pop()

    def handle_data(self, data: str) -> None:
        for ident in self._open:
            if ident:
                self.text[ident] += data


def _dom(html_text: str) -> _ById:
    p = _ById()
    p.feed(html_text)
    return p


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("browser")
    results = make_results_dir(root / "results", n_steps=12)
    return build_report(results)


def test_page_loads_and_script_builds_the_viewer(report: Path, tmp_path: Path) -> None:
    dom = _dom(_chromium(tmp_path / "p", report.as_uri(), "--dump-dom"))
    # the picker options, the step label and the state badge exist only after the script ran
    assert dom.options == 2
    assert dom.text["step-label"].strip() == "step 0 / 12"
    assert dom.text["state"].strip() in ("BS", "CS", "OT", "CV", "TC")
    assert dom.attrs["frame"]["src"] == "viewer/0/frames/000.jpg"
    assert "cognav" in dom.text["episode-info"]
    assert "table-comparison" in dom.attrs


def test_slider_position_from_the_url_swaps_frame_and_map(report: Path, tmp_path: Path) -> None:
    url = report.as_uri() + "#episode=cognav%2Fhouse0-0000&step=5&selftest=1"
    dom = _dom(_chromium(tmp_path / "p", url, "--dump-dom"))
    assert dom.attrs["step"]["max"] == "12"
    assert dom.text["step-label"].strip() == "step 5 / 12"
    assert dom.attrs["frame"]["src"] == "viewer/0/frames/005.jpg"
    assert dom.attrs["map"]["src"] == "viewer/0/maps/004.png"  # latest map at or before 5
    # the page's own check moved the slider end to end and saw the frame change
    assert dom.attrs["selftest"]["data-result"] == "pass"
    # another step, another episode (picked by its id): another frame
    url2 = report.as_uri() + "#episode=house1-0001&step=9"
    dom2 = _dom(_chromium(tmp_path / "p2", url2, "--dump-dom"))
    assert dom2.attrs["frame"]["src"] == "viewer/1/frames/009.jpg"
    assert dom2.text["decision"].startswith("decision at step 8state")
    assert "Step 8: target" in dom2.text["decision"]  # the prompt of that decision


def test_screenshot_is_not_blank(report: Path, tmp_path: Path) -> None:
    shot = tmp_path / "viewer.png"
    url = report.as_uri() + "#episode=cognav%2Fhouse0-0000&step=6&view=viewer"
    _chromium(
        tmp_path / "p", url, f"--screenshot={shot}", "--window-size=1280,900", "--hide-scrollbars"
    )
    img = np.asarray(iio.imread(shot))[..., :3]
    assert img.shape[:2] == (900, 1280)
    assert img.astype(float).std() > 20.0
    colours = np.unique(img.reshape(-1, 3)[::7], axis=0)
    assert len(colours) > 100  # text, plots and the frame, not a flat page
