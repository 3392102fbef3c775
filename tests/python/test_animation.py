"""`simulate --animate`: the HTML page plays in a real browser (headless
Chromium from Debian, installed by .ci/run): two instants of the vertical
jump, taken with the page's `?t=` parameter, show the hoop in different
places and are different pictures."""

import pathlib
import re
import shutil
import subprocess

import pytest
from PIL import Image  # Pillow comes with matplotlib (requirements-test.txt)

from conftest import ROOT


def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium is not installed: .ci/run installs the Debian package `chromium`")
    return exe


def screenshot(page, t, out, profile):
    subprocess.run(
        [
            chromium(),
            "--headless",
            "--no-sandbox",  # CI runs as root
            "--disable-gpu",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            "--window-size=900,500",
            "--virtual-time-budget=2000",
            f"--screenshot={out}",
            f"{page.as_uri()}?t={t}",
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    return Image.open(out).convert("RGB")


def hoop_centroid(img):
    """Centre of the pure-red pixels: the page draws only the hoop and its
    rim mark in #ff0000."""
    w, h = img.size
    px = img.load()
    pts = [(x, y) for y in range(0, h) for x in range(0, w) if px[x, y][0] > 200 and px[x, y][1] < 60 and px[x, y][2] < 60]
    assert len(pts) > 50, "the hoop is drawn"
    return sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    d = tmp_path_factory.mktemp("anim")
    html = d / "vj.html"
    subprocess.run(
        ["cargo", "run", "--release", "-q", "--", "simulate", "--reference", "vertical-jump",
         "--out", str(d / "vj.csv"), "--animate", str(html), "--animate-speed", "0.25"],
        cwd=ROOT,
        check=True,
    )
    return html


def test_animation_plays_in_a_browser_and_the_hoop_moves(page, tmp_path):
    text = page.read_text()
    # Self-contained: no external script, style or data.
    assert "src=" not in text and "href=" not in text and "fetch(" not in text
    assert '"speed":0.25' in text
    # At 1 s the robot rolls near the start; at 6.5 s it is in the air, about
    # 2 m on (README: the vertical jump lifts off 2.09 m from the start).
    a = screenshot(page, 1.0, tmp_path / "a.png", tmp_path / "prof")
    b = screenshot(page, 6.5, tmp_path / "b.png", tmp_path / "prof")
    assert a.size == b.size
    assert a.tobytes() != b.tobytes(), "the two instants look the same"
    (xa, ya), (xb, yb) = hoop_centroid(a), hoop_centroid(b)
    assert xb - xa > 100, f"the hoop moved right: {xa:.0f} -> {xb:.0f} px"
    assert ya - yb > 5, f"the hoop is higher in flight: {ya:.0f} -> {yb:.0f} px"


def dom(page, query, profile):
    """The page's DOM after its script ran, for the URL query `query`."""
    r = subprocess.run(
        [
            chromium(),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            f"--user-data-dir={profile}",
            "--virtual-time-budget=1000",
            "--dump-dom",
            f"{page.as_uri()}?{query}",
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    return r.stdout


def test_an_invalid_speed_in_the_url_is_ignored_or_clamped_with_a_note(page, tmp_path):
    """Red team: `?speed=` was used as given (0, negative, NaN, huge). The
    page plays at a speed within its range and says what it did with an
    invalid one; a valid one is used as is, without a note. The page was
    written at speed 0.25."""
    cases = {
        "speed=0.5": ("0.5", False),
        "speed=0": ("0.25", True),
        "speed=-1": ("0.25", True),
        "speed=NaN": ("0.25", True),
        "speed=abc": ("0.25", True),
        "speed=1e9": ("100", True),
        "speed=1e-9": ("0.01", True),
    }
    for query, (speed, noted) in cases.items():
        html = dom(page, f"t=1&{query}", tmp_path / "prof")
        clock = re.search(r'id="clock"[^>]*>([^<]*)<', html)
        assert clock is not None and f"(x {speed} real time)" in clock.group(1), (query, clock and clock.group(1))
        note = re.search(r'id="note"[^>]*>([^<]*)<', html)
        shown = note is not None and note.group(1).strip() != ""
        assert shown == noted, (query, note and note.group(1))
