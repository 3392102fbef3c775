"""The example scripts run (CI runs them here): the quick start, the
Gymnasium loop, and the cross-entropy search, which must beat the paper's
vertical jump (it asserts so itself)."""

import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples" / "python"


@pytest.mark.parametrize("script", ["quickstart.py", "gym_random.py", "cem_jump.py"])
def test_example_runs(script):
    r = subprocess.run([sys.executable, str(EXAMPLES / script)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    if script == "cem_jump.py":
        assert "the paper's vertical jump in 8 s" in r.stdout
