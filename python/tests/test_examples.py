"""The example scripts run (CI runs them here): the quick start, the
Gymnasium loop, and the cross-entropy search, which must beat the paper's
vertical jump (it asserts so itself)."""

import json
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "python"


@pytest.mark.parametrize("script", ["quickstart.py", "gym_random.py", "cem_jump.py"])
def test_example_runs(script):
    r = subprocess.run([sys.executable, str(EXAMPLES / script)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    if script == "cem_jump.py":
        assert "the paper's vertical jump in 8 s" in r.stdout


def test_the_quick_start_prints_what_the_cli_computes():
    """Its first line is the CLI's `simulate` of the same case, to the
    digits it prints (the package is the same library; the CLI is the
    other way to it)."""
    r = subprocess.run([sys.executable, str(EXAMPLES / "quickstart.py")], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    cli = subprocess.run([str(ROOT / "target" / "release" / "wheelbot"), "-q", "simulate",
                          "--reference", "vertical-jump", "--set", "mu=0.6", "--set", "e_n=0.3",
                          "--summary-json", "-"], capture_output=True, text=True, timeout=600)
    assert cli.returncode == 0, cli.stderr
    s = json.loads(cli.stdout)
    m = re.search(r"lift-off ([\d.]+) s, first apex ([\d.]+) body lengths, (\d+) jumps", r.stdout)
    assert m, r.stdout
    assert m.group(1) == f"{s['liftoff_time']:.4f}"
    assert m.group(2) == f"{s['apex_body_lengths']:.3f}"
    assert int(m.group(3)) == s["jumps"]
