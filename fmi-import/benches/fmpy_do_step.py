"""Cost of one fmi2DoStep through fmpy's FMU2Slave, for the same two FMUs
and the same stretch as benches/do_step.rs (the Rust importer):

  * WheelPendulum, reference = 1 (the built-in vertical jump), 1 ms steps
    while rolling, batches of 1000 steps from t = 1 s, the state saved there
    and restored (untimed) before each batch;
  * Trivial (tests/trivial), whose DoStep only adds h to the time: what an
    importer costs per call when the model costs nothing.

Prints the per-step cost of each (median over batches) and their ratio.

    .venv/bin/python fmi-import/benches/fmpy_do_step.py [--wheel FMU] [--batches N]

The trivial FMU is compiled from tests/trivial with the system C compiler
(`cc`, or $CC) into a temporary directory. WheelPendulum comes from
$WHEELBOT_FMU or <workspace>/target/fmu/WheelPendulum.fmu
(`cargo run --release -p fmu`).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

HERE = Path(__file__).resolve().parent
CRATE = HERE.parent
WORKSPACE = CRATE.parent

H = 1e-3
T0 = 1.0
BATCH = 1000


def build_trivial(tmp: Path) -> Path:
    src = CRATE / "tests" / "trivial"
    so = tmp / "Trivial.so"
    cc = os.environ.get("CC", "cc")
    subprocess.run(
        [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-o", str(so), str(src / "trivial.c")],
        check=True,
    )
    fmu = tmp / "Trivial.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(src / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/Trivial.so")
    return fmu


def prepare(fmu_path: Path, tmp: Path, integers: dict):
    md = read_model_description(str(fmu_path))
    unzipdir = extract(str(fmu_path), unzipdir=str(tmp / md.coSimulation.modelIdentifier))
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="bench",
    )
    slave.instantiate()
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    for name, value in integers.items():
        slave.setInteger([vrs[name]], [value])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for k in range(round(T0 / H)):
        slave.doStep(k * H, H, 0)
    return slave


def per_step_seconds(slave, batches: int) -> float:
    state = slave.getFMUstate()
    costs = []
    for _ in range(batches):
        slave.setFMUstate(state)
        do_step = slave.doStep
        start = time.perf_counter_ns()
        for k in range(BATCH):
            do_step(T0 + k * H, H, 0)
        costs.append((time.perf_counter_ns() - start) / BATCH * 1e-9)
    slave.freeFMUstate(state)
    return statistics.median(costs)


def fmt(seconds: float) -> str:
    return f"{seconds * 1e6:9.3f} µs" if seconds >= 1e-6 else f"{seconds * 1e9:9.1f} ns"


def main() -> int:
    default_wheel = os.environ.get("WHEELBOT_FMU", str(WORKSPACE / "target" / "fmu" / "WheelPendulum.fmu"))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--wheel", default=default_wheel, help="WheelPendulum.fmu (default: %(default)s)")
    ap.add_argument("--batches", type=int, default=30, help="batches of 1000 steps (default: %(default)s)")
    args = ap.parse_args()
    wheel = Path(args.wheel)
    if not wheel.is_file():
        print(f"{wheel} not found: build it with `cargo run --release -p fmu`", file=sys.stderr)
        return 2

    tmp = Path(tempfile.mkdtemp(prefix="fmpy-bench-"))
    try:
        trivial = build_trivial(tmp)
        results = {}
        for name, path, integers in [
            ("WheelPendulum", wheel, {"reference": 1}),
            ("Trivial", trivial, {}),
        ]:
            slave = prepare(path, tmp, integers)
            results[name] = per_step_seconds(slave, args.batches)
            slave.terminate()
            slave.freeInstance()
        print(f"fmpy {__import__('fmpy').__version__}, per fmi2DoStep (median of {args.batches} batches of {BATCH}):")
        for name, cost in results.items():
            print(f"  {name:<14}{fmt(cost)}")
        print(f"  ratio WheelPendulum / Trivial: {results['WheelPendulum'] / results['Trivial']:.1f}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
