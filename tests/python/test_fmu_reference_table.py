"""The optimiser's best reference replayed through the FMU (reference = 3,
the table in `reference_file`) with fmpy: the same run as the optimiser's
best run (`best_run.csv`, what `simulate --reference-file` gives), so the
same flights, to 1e-9."""

import csv
import json
import subprocess

from fmpy import simulate_fmu

from conftest import ROOT

COMPARED = ["x", "y", "phi", "theta", "psi_dot", "psi_dot_target", "x_com", "y_com", "energy"]


def test_best_profile_replays_through_the_fmu(fmu_path, tmp_path):
    out = tmp_path / "opt"
    subprocess.run(
        ["cargo", "run", "--release", "-q", "--", "optimize", "--objective", "max-apex",
         "--generations", "3", "--population", "6", "--set", "mu=0.6", "--out-dir", str(out)],
        cwd=ROOT,
        check=True,
    )
    summary = json.loads((out / "summary.json").read_text())
    best = summary["best_run"]
    with open(out / "best_run.csv") as f:
        rows = list(csv.DictReader(f))
    grid = {round(float(r["time"]), 12): r for r in rows if r["event"] == ""}
    events = [r for r in rows if r["event"] in ("liftoff", "bounce", "landing")]

    r = simulate_fmu(
        fmu_path,
        start_values={"reference": 3, "reference_file": str(out / "best_reference.csv"),
                      "contact_model": 1, "mu": 0.6},
        step_size=1e-3, output_interval=1e-3, stop_time=8.0,
        output=COMPARED + ["jumps", "landings", "liftoff_time", "landing_time"],
    )
    compared = 0
    for row in r:
        c = grid.get(round(float(row["time"]), 12))
        assert c is not None, f"no row of the best run at t = {row['time']}"
        for n in COMPARED:
            a, b = float(row[n]), float(c[n])
            assert abs(a - b) <= 1e-9 * max(1.0, abs(b)), (row["time"], n, a, b)
        assert int(row["jumps"]) == int(c["jumps"]) and int(row["landings"]) == int(c["landings"])
        compared += 1
    assert compared == len(r) == 8001
    # The same flights: as many, the first one's lift-off and landing at the
    # same instants (the FMU locates them inside its steps).
    assert best["jumps"] >= 1 and len(events) >= 1
    assert int(r["jumps"][-1]) == best["jumps"] and int(r["landings"][-1]) == best["landings"]
    assert abs(r["liftoff_time"][-1] - best["liftoff_time"]) < 1e-9
    assert abs(r["landing_time"][-1] - best["landing_time"]) < 1e-9


# Run in a child process: a regression would hang inside the FMU, where no
# Python timeout reaches.
CHILD = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import ctypes as C
from fmi2_ctypes import Binary, fmi2OK, ints, vrs
from fmpy import read_model_description
md = read_model_description(sys.argv[3])
vr = {v.name: v.valueReference for v in md.modelVariables}
b = Binary(sys.argv[2])
out = []
for path in sys.argv[4:]:
    c = b.instantiate(md.guid.encode())
    assert b.fmi2SetInteger(c, vrs(vr["reference"]), 1, ints(3)) == fmi2OK
    s = (C.c_char_p * 1)(path.encode())
    assert b.fmi2SetString(c, vrs(vr["reference_file"]), 1, s) == fmi2OK
    assert b.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == fmi2OK
    assert b.fmi2EnterInitializationMode(c) == fmi2OK
    status = b.fmi2ExitInitializationMode(c)
    out.append([path, status, b.errors()[-1][4] if b.errors() else ""])
    b.fmi2FreeInstance(c)
print(json.dumps(out))
"""


def test_a_reference_file_that_is_not_a_regular_file_is_an_error_not_a_hang(unpacked, fmu_path, tmp_path):
    """Red team: `reference_file` naming a FIFO blocked
    fmi2ExitInitializationMode forever, /dev/zero read forever. Each is
    fmi2Error at once, with a log message naming the file."""
    import os
    import pathlib
    import sys

    _, so = unpacked
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    r = subprocess.run(
        [sys.executable, "-c", CHILD, str(pathlib.Path(__file__).parent), str(so), fmu_path, str(fifo), "/dev/zero"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    for path, status, message in json.loads(r.stdout):
        assert status == 3, (path, status)  # fmi2Error
        assert path in message and "not a regular file" in message, message
