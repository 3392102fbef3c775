"""Every file under examples/ runs in CI, and what the scripts print is
true: their figures are checked against `wheelbot simulate` of the same
case (the FMU, stepped by fmpy or through the bridge, computes the same
trajectory, which does not depend on the communication grid)."""

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import ROOT

EXAMPLES = ROOT / "examples"
PY = os.environ.get("WHEELBOT_PYTHON", sys.executable)
WHEELBOT = ROOT / "target" / "release" / "wheelbot"

# Each file, and the test that runs it.
COVERED = {
    "fmpy_vertical_jump.py": "test_examples.py::test_fmpy_vertical_jump_prints_what_the_simulation_gives",
    "zenoh_step.py": "test_examples.py::test_zenoh_step_prints_what_the_simulation_gives",
    "zenoh/router.json5": "bridge/tests/router_acl.rs",
    "zenoh/bridge-client.json5": "bridge/tests/router_acl.rs",
    "zenoh/users.txt": "bridge/tests/router_acl.rs",
    "python/quickstart.py": "python/tests/test_examples.py",
    "python/gym_random.py": "python/tests/test_examples.py",
    "python/cem_jump.py": "python/tests/test_examples.py",
}


def test_every_example_is_run_by_a_test():
    files = sorted(str(p.relative_to(EXAMPLES)) for p in EXAMPLES.rglob("*") if p.is_file()
                   and "__pycache__" not in p.parts)
    assert files == sorted(COVERED), "a file under examples/ that no test runs (add it to COVERED and a test)"
    for f, test in COVERED.items():
        if "/" in test.split("::")[0]:
            source = (ROOT / test).read_text()
            assert os.path.basename(f) in source, f"{test} uses {f}"


@pytest.fixture(scope="module")
def cli_summary():
    """`wheelbot simulate` of the FMU's default experiment: the paper's
    vertical jump, the full contact model, to 8 s."""
    r = subprocess.run([str(WHEELBOT), "-q", "simulate", "--reference", "vertical-jump", "--t-end", "8",
                        "--summary-json", "-"], capture_output=True, text=True, check=True, timeout=120)
    return json.loads(r.stdout)


def numbers(pattern, text):
    m = re.search(pattern, text)
    assert m, f"`{pattern}` in {text!r}"
    return m.groups()


def test_fmpy_vertical_jump_prints_what_the_simulation_gives(tmp_path, fmu_path, cli_summary):
    png = tmp_path / "vj.png"
    r = subprocess.run([PY, str(EXAMPLES / "fmpy_vertical_jump.py"), "--fmu", fmu_path, "--out", str(png)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lift, land, jumps, end, apex = numbers(
        r"first lift-off ([\d.]+) s, first landing ([\d.]+) s, (\d+) lift-offs to ([\d.]+) s, "
        r"highest y ([\d.]+) m", r.stdout)
    s = cli_summary
    # Events are located inside the steps: the same instants as the CLI's.
    assert abs(float(lift) - s["liftoff_time"]) < 2e-6, (lift, s["liftoff_time"])
    assert abs(float(land) - s["landing_time"]) < 2e-6, (land, s["landing_time"])
    assert int(jumps) == s["jumps"]
    assert float(end) == pytest.approx(s["end_time"])
    # The highest y on the 1 ms grid is at most the exact apex, and within
    # what 1 ms near an apex can miss (g dt² / 2, and the printed digits).
    top = max(f["apex_y"] for f in s["flights"])
    assert top - 1e-3 <= float(apex) <= top + 1e-4, (apex, top)


def free_port():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_zenoh_step_prints_what_the_simulation_gives(fmu_path, cli_summary, cli_vertical_jump_full, tmp_path):
    # The bridge serves the FMU on a free loopback port (the example's
    # defaults, tcp/127.0.0.1:7447 and wheelbot/wheel, given explicitly).
    port = free_port()
    key = "wheelbot/example"
    bridge = subprocess.Popen([str(WHEELBOT), "bridge", "--fmu", fmu_path, "--key", key,
                               "--listen", f"tcp/127.0.0.1:{port}"], stderr=subprocess.PIPE, text=True)
    try:
        out = tmp_path / "steps.csv"
        deadline = time.time() + 60
        while True:
            r = subprocess.run([PY, str(EXAMPLES / "zenoh_step.py"), "--connect", f"tcp/127.0.0.1:{port}",
                                "--key", key, "--csv", str(out)], capture_output=True, text=True, timeout=300)
            if r.returncode == 0 or time.time() > deadline or bridge.poll() is not None:
                break
            time.sleep(0.5)  # the bridge not up yet
        assert r.returncode == 0, r.stderr
    finally:
        bridge.send_signal(signal.SIGINT)
        bridge.wait(timeout=20)
    steps, end, lift, land, landings, x = numbers(
        r"(\d+) steps to ([\d.]+) s: first lift-off at ([\d.]+) s, first landing at ([\d.]+) s, "
        r"(\d+) landings, x = (-?[\d.]+) m", r.stdout)
    s = cli_summary
    assert int(steps) == 8000 and float(end) == pytest.approx(8.0), "to 8 s in 1 ms steps"
    assert abs(float(lift) - s["liftoff_time"]) < 2e-6
    assert abs(float(land) - s["landing_time"]) < 2e-6
    assert int(landings) == s["landings"]
    rows = out.read_text().splitlines()
    assert len(rows) == 8001 and rows[0].startswith("time,")
    # The hoop's x at 8 s, as the CLI's run has it.
    cli_end = [r for r in cli_vertical_jump_full if float(r["time"]) == 8.0][-1]
    assert abs(float(x) - float(cli_end["x"])) <= 0.5e-4 + 1e-9, (x, cli_end["x"])
