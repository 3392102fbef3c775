"""Fixtures of the Python package's tests: the checkout, the `wheelbot`
CLI and the FMU (built by scripts/test.sh; `cargo run` builds what is
missing)."""

import csv
import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def run_cli(tmp_path, *args):
    """`wheelbot simulate ... --out --summary-json`: (rows as dicts of
    strings, the summary dict)."""
    out = tmp_path / "run.csv"
    summary = tmp_path / "summary.json"
    subprocess.run(
        ["cargo", "run", "--release", "-q", "--", "simulate", "--out", str(out),
         "--summary-json", str(summary), *args],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )
    with open(out) as f:
        rows = list(csv.DictReader(f))
    return rows, json.loads(summary.read_text())


def cli_error(*args):
    """The message `wheelbot simulate` exits with (status 2)."""
    r = subprocess.run(
        ["cargo", "run", "--release", "-q", "--", "simulate", "--out", os.devnull, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert r.returncode != 0, args
    return r.stderr.strip().splitlines()[-1]


@pytest.fixture(scope="session")
def fmu_path():
    p = pathlib.Path(os.environ.get("WHEELBOT_FMU", ROOT / "target" / "fmu" / "WheelPendulum.fmu"))
    if not p.exists():
        pytest.fail(f"{p} does not exist: build it with `cargo run --release -p fmu`")
    return str(p)
