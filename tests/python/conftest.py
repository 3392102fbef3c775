"""Fixtures of the FMU tests: the built FMU, its unpacked binary, and a run
of the `wheelbot simulate` CLI to compare against."""

import csv
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def fmu_path():
    p = pathlib.Path(os.environ.get("WHEELBOT_FMU", ROOT / "target" / "fmu" / "WheelPendulum.fmu"))
    if not p.exists():
        pytest.fail(f"{p} does not exist: build it with `cargo run --release -p fmu`")
    return str(p)


@pytest.fixture(scope="session")
def unpacked(fmu_path, tmp_path_factory):
    from fmpy import extract, read_model_description

    d = pathlib.Path(extract(fmu_path, unzipdir=str(tmp_path_factory.mktemp("fmu"))))
    md = read_model_description(fmu_path)
    so = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return md, so


def run_cli(tmp_path, *args):
    """Runs `wheelbot simulate` and returns (header, rows as dicts of floats)."""
    out = tmp_path / "run.csv"
    subprocess.run(
        ["cargo", "run", "--release", "-q", "--", "simulate", "--out", str(out), *args],
        cwd=ROOT,
        check=True,
    )
    with open(out) as f:
        r = csv.DictReader(f)
        rows = [dict(row) for row in r]
    return rows


@pytest.fixture(scope="session")
def cli_vertical_jump(tmp_path_factory):
    # The paper's model: the run ends at the first landing (the full
    # contact model, the default, goes on bouncing).
    return run_cli(tmp_path_factory.mktemp("cli"), "--reference", "vertical-jump", "--set", "contact_model=0")
