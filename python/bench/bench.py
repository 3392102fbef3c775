"""Benchmarks of the Python package, each a ratio against a baseline
measured in the same run (the VM is shared and noisy: read the ratios).

    .venv/bin/python python/bench/bench.py            # everything
    .venv/bin/python python/bench/bench.py batch sim batchsim

- batch: ``wheelbot.batch`` runs per second against the Rust library's own
  throughput on the same runs (``cargo bench --bench throughput``: the
  full model's vertical jump, 8 s at 1 kHz, rtol 1e-9, total-distance),
  on 1 thread and on every core; wall and CPU-second rates.
- sim: ``Sim.step`` per call against fmpy's ``doStep`` on WheelPendulum.fmu
  (target/fmu, built by ``cargo run --release -p fmu``), same steps.
- batchsim: ``BatchSim`` environment steps per second at a 10 ms control
  step.
- mujoco: see python/bench/mujoco_bench.py (its own venv).
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys
import time

import numpy as np

import wheelbot

ROOT = pathlib.Path(__file__).resolve().parents[2]
CORES = os.cpu_count() or 1


def timed(f, *a, **k):
    w0, c0 = time.perf_counter(), time.process_time()
    r = f(*a, **k)
    return r, time.perf_counter() - w0, time.process_time() - c0


def rust_throughput():
    """(1 thread wall, 1 thread CPU, all wall, all CPU) runs/s at rtol 1e-9
    from `cargo bench --bench throughput`."""
    out = subprocess.run(["cargo", "bench", "-q", "--bench", "throughput"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    block = out.split("rtol 1e-9:")[1].split("rtol")[0]
    one = re.search(r"1 thread:\s+(\d+) runs/s wall,\s+(\d+) per CPU", block)
    all_ = re.search(r"threads:\s+(\d+) runs/s wall .*?,\s+(\d+) per CPU", block)
    return tuple(float(x) for x in (*one.groups(), *all_.groups())), out


def bench_batch(n=2000):
    params = {"mu": np.full(n, wheelbot.Params().mu)}  # n copies of the defaults
    wheelbot.batch({"mu": np.full(20, 0.4)}, threads=1)  # warm up
    res = {}
    for threads in (1, CORES):
        _, w, c = timed(wheelbot.batch, params, reference="vertical-jump", t_end=8.0, dt=1e-3,
                        objective="total-distance", threads=threads)
        res[threads] = (n / w, n / c)
    return res


def bench_batch_vs_rust():
    print("batch: full-model vertical jump, 8 s at 1 kHz, rtol 1e-9, total-distance")
    py1 = bench_batch()
    (r1w, r1c, raw, rac), _ = rust_throughput()
    py2 = bench_batch()
    for label, threads, rw, rc in [("1 thread", 1, r1w, r1c), (f"{CORES} threads", CORES, raw, rac)]:
        pw = max(py1[threads][0], py2[threads][0])
        pc = max(py1[threads][1], py2[threads][1])
        print(f"  {label}: Python {pw:7.0f} runs/s wall ({pc:.0f} per CPU s), Rust {rw:7.0f} "
              f"({rc:.0f} per CPU s): wall x{pw / rw:.3f}, CPU x{pc / rc:.3f}")


def fmpy_steps(h, n, inputs, read=False):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = str(ROOT / "target" / "fmu" / "WheelPendulum.fmu")
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    if inputs is None:
        s.setInteger([vr["reference"]], [1])
    s.enterInitializationMode()
    s.exitInitializationMode()
    ref = [vr["psi_dot_ref"]]
    outs = [vr[n] for n in wheelbot.OUTPUTS if n not in ("time", "phase", "jumps", "landings")]
    ints = [vr[n] for n in ("phase", "jumps", "landings")]
    t = 0.0
    t0 = time.perf_counter()
    if inputs is None:
        for _ in range(n):
            s.doStep(t, h)
            t += h
            if read:
                s.getReal(outs)
                s.getInteger(ints)
    else:
        for a in inputs:
            s.setReal(ref, [a])
            s.doStep(t, h)
            t += h
            if read:
                s.getReal(outs)
                s.getInteger(ints)
    dt = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return dt / n


def sim_steps(h, n, inputs):
    out = np.zeros(len(wheelbot.OUTPUTS))
    if inputs is None:
        sim = wheelbot.Sim(reference="vertical-jump")
        t0 = time.perf_counter()
        for _ in range(n):
            sim.step(None, h, out)
    else:
        sim = wheelbot.Sim()
        t0 = time.perf_counter()
        for a in inputs:
            sim.step(a, h, out)
    return (time.perf_counter() - t0) / n


def bench_sim():
    print("Sim.step against fmpy's doStep on WheelPendulum.fmu (the same steps, best of 3)")
    n1 = 5000  # 5 s at 1 ms: the vertical jump's ramp and pre-swing
    t10 = np.arange(520) * 0.01
    swing = list(np.where(t10 < 5.0, -2.0 * t10, -40.0))
    for label, h, n, inputs in [("built-in reference, 1 ms steps", 1e-3, n1, None),
                                ("psi_dot_ref set every 10 ms step", 1e-2, len(swing), swing)]:
        f = min(fmpy_steps(h, n, inputs) for _ in range(3))
        fr = min(fmpy_steps(h, n, inputs, read=True) for _ in range(3))
        s = min(sim_steps(h, n, inputs) for _ in range(3))
        print(f"  {label}: Sim.step {s * 1e6:6.2f} us (all outputs returned); fmpy doStep "
              f"{f * 1e6:6.2f} us (x{f / s:.1f}), doStep + getReal/getInteger of the outputs "
              f"{fr * 1e6:6.2f} us (x{fr / s:.1f})")


def bench_batchsim():
    print(f"BatchSim: environment steps per second at a 10 ms control step, {CORES} threads")
    for n, kind in [(1000, "the paper's swing"), (4096, "the paper's swing"),
                    (1000, "random actions")]:
        bs = wheelbot.BatchSim(n, dt=0.01)
        rng = np.random.default_rng(0)
        steps = 800
        acts = [np.full(n, -2.0 * k * 0.01 if k < 500 else (-40.0 if k < 520 else 200.0))
                for k in range(steps)] if kind != "random actions" else \
            [rng.uniform(-200, 200, n) for _ in range(steps)]
        w0, c0 = time.perf_counter(), time.process_time()
        for a in acts:
            bs.step(a)
        w, c = time.perf_counter() - w0, time.process_time() - c0
        print(f"  n = {n}, {kind}, 8 s: {n * steps / w:10.0f} steps/s wall, "
              f"{n * steps / c * CORES:10.0f} on an idle {CORES}-core machine (CPU time)")


if __name__ == "__main__":
    which = sys.argv[1:] or ["batch", "sim", "batchsim"]
    load = open("/proc/loadavg").read().split()[0]
    print(f"wheelbot {wheelbot.__version__}, {CORES} cores, load average {load}")
    if "sim" in which:
        bench_sim()
    if "batchsim" in which:
        bench_batchsim()
    if "batch" in which:
        bench_batch_vs_rust()
