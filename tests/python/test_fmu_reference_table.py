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
