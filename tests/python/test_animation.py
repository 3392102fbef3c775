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


def body_data(page, query, profile):
    """The page's `data-*` attributes of <body> after its script ran."""
    html = dom(page, query, profile)
    body = re.search(r"<body([^>]*)>", html).group(1)
    return dict(re.findall(r'data-([\w-]+)="([^"]*)"', body)), html


def test_the_phase_is_named_and_coloured_and_the_flight_numbered(page, tmp_path):
    """Issue 17: the page names the phase (rolling, slipping, flight), in
    its colour, and the flight under way. The instants come from the run's
    CSV (phase column), not from the page."""
    import csv

    rows = list(csv.DictReader(open(page.parent / "vj.csv")))
    def phase_at(t):
        return [r for r in rows if float(r["time"]) <= t and r["event"] == ""][-1]
    # A slip of tens of ms before lift-off, and the flights' numbers.
    cases = {1.0: ("rolling", "before the first flight"), 5.016: ("slipping", None),
             5.33: ("flight", "flight 1"), 6.0: ("flight", "flight 3")}
    colours = {"rolling": "rgb(0, 114, 178)", "slipping": "rgb(213, 94, 0)", "flight": "rgb(0, 158, 115)"}
    for t, (phase, flight) in cases.items():
        want = {"0": "rolling", "1": "slipping", "2": "flight"}[phase_at(t)["phase"]]
        assert want == phase, f"the CSV's phase at {t} s is {want}"
        data, html = body_data(page, f"t={t}", tmp_path / "prof")
        assert data["phase"] == phase, (t, data)
        badge = re.search(r'id="phase"[^>]*style="([^"]*)"[^>]*>([^<]*)<', html)
        assert badge and badge.group(2) == phase and colours[phase] in badge.group(1), (t, badge and badge.groups())
        shown = re.search(r'id="flight"[^>]*>([^<]*)<', html).group(1)
        if flight:
            assert shown == flight, (t, shown)
        if phase == "flight":
            jumps = int(phase_at(t)["jumps"])
            assert data["flight"] == str(jumps) and shown == f"flight {jumps}", (t, data, shown)


def test_the_scale_bar_is_in_metres_and_body_lengths(page, tmp_path):
    data, html = body_data(page, "t=1", tmp_path / "prof")
    metres, body = float(data["scale-metres"]), float(data["scale-body-lengths"])
    assert metres > 0 and abs(body - metres / (2 * 0.076)) < 1e-9, data  # a body length is 2R
    text = re.search(r'id="scaletext"[^>]*>([^<]*)<', html).group(1)
    assert text == f"{metres:g} m = {float(f'{body:.3g}'):g} body lengths", text


def test_the_slider_scrubs_and_the_buttons_and_keys_step_frames(page, tmp_path):
    """In the browser: a page that frames the animation clicks its frame
    buttons, moves its slider and presses the arrow keys, and writes what
    the animation then shows."""
    probe = page.parent / "probe.html"
    probe.write_text("""<!DOCTYPE html><html><body><pre id="out">pending</pre>
<iframe id="f" src="vj.html?t=5.0" width="900" height="500"></iframe>
<script>
const f = document.getElementById("f");
f.onload = () => {
  const d = f.contentDocument, b = d.body.dataset, r = {};
  r.start = +b.frame; r.start_t = +b.t; r.label = d.getElementById("play").textContent;
  for (let i = 0; i < 3; i++) d.getElementById("fwd").click();
  r.fwd3 = +b.frame;
  d.getElementById("back").click();
  r.back1 = +b.frame;
  const s = d.getElementById("slider");
  r.min = +s.min; r.max = +s.max;
  s.value = 6.5; s.dispatchEvent(new Event("input"));
  r.slid_t = +b.t; r.slid_phase = b.phase;
  d.dispatchEvent(new KeyboardEvent("keydown", {key: "ArrowRight"}));
  r.key = +b.frame; r.key_t = +b.t;
  r.playing = d.getElementById("play").textContent;
  document.getElementById("out").textContent = JSON.stringify(r);
};
</script></body></html>""")
    out = subprocess.run(
        [chromium(), "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp_path / 'prof'}",
         "--allow-file-access-from-files", "--virtual-time-budget=3000", "--dump-dom", probe.as_uri()],
        check=True, capture_output=True, text=True, timeout=120).stdout
    import json
    r = json.loads(re.search(r'<pre id="out">([^<]*)</pre>', out).group(1))
    assert r["fwd3"] == r["start"] + 3 and r["back1"] == r["start"] + 2, r
    assert r["min"] == 0 and abs(r["max"] - 8.0) < 0.01, r
    assert abs(r["slid_t"] - 6.5) < 0.01 and r["slid_phase"] == "flight", r
    assert r["key"] > 0 and r["key_t"] > r["slid_t"], r
    assert r["label"] == "play", "a page opened at ?t= holds that instant: its button offers to play"
    assert r["playing"] == "play", "scrubbing and stepping pause the playback"
