"""wheelbot against MuJoCo (mjbatch) on a planar model of the same robot.

Runs in its own venv, beside the wheelbot one (MuJoCo is no test
dependency; mjbatch 0.1.4 pins mujoco 3.14.0):

    python3 -m venv .venv-bench
    .venv-bench/bin/pip install mjbatch==0.1.4 ./python
    .venv-bench/bin/python python/bench/mujoco_bench.py

The MuJoCo model is the paper's robot (the defaults of docs/src/model.md): a hoop of
mass m_o and inertia m_o R^2 (a sphere of radius R as its contact with the
floor: the same point contact in the plane), a point pendulum m_p at l_p on
a hinge at its centre, planar (slides x and z, hinges about y), gravity g,
Coulomb friction mu = 0.4 (condim 3, elliptic cone), and the paper's
controller as a velocity actuator (tau = k_p (psi_dot_ref - psi_dot),
clamped to tau_max) driven by the vertical-jump reference, updated every
1 ms. MuJoCo's contact is soft: its time step sets how the contact force
builds up and so when the normal force reaches zero. The script first finds
the largest time step (halving from 1 ms) whose first lift-off (the hoop's
contact gone) is within 1 ms of wheelbot's, then times whole 8 s runs
batched on every core against wheelbot.batch of the same runs, and 10 ms
control steps of mjbatch against wheelbot.BatchSim.
"""

from __future__ import annotations

import os
import time

import mujoco
import numpy as np

import wheelbot
from mjbatch import Batch

P = wheelbot.Params()
CORES = os.cpu_count() or 1
CTRL_DT = 1e-3

XML = f"""
<mujoco model="wheelbot-planar">
  <option timestep="{{dt}}" gravity="0 0 -{P.g}" integrator="implicitfast" cone="elliptic"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 1 0.1" friction="{P.mu} 0 0" condim="3"
          solref="{{tc}} 1"/>
    <body name="hoop" pos="0 0 {P.R}">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="phi" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="{P.m_o}" diaginertia="{P.I_o / 2} {P.I_o} {P.I_o / 2}"/>
      <geom name="rim" type="sphere" size="{P.R}" mass="0" friction="{P.mu} 0 0" condim="3"
            solref="{{tc}} 1"/>
      <body name="pendulum" pos="0 0 0">
        <joint name="psi" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -{P.l_p}" mass="{P.m_p}" diaginertia="1e-9 1e-9 1e-9"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="motor" joint="psi" kv="{P.k_p}" forcelimited="true"
              forcerange="-{P.tau_max} {P.tau_max}" ctrllimited="false"/>
  </actuator>
</mujoco>
"""


def reference(t):
    """The paper's vertical jump (rad/s)."""
    return np.where(t < 5.0, -2.0 * t, np.where(t < 5.2, -40.0, 200.0))


def model(dt: float) -> mujoco.MjModel:
    """The model at time step dt, its contact as stiff as MuJoCo allows
    there (solref's time constant 2 dt; its default, 20 ms, is a soft floor
    that lifts off 2 ms early whatever the step)."""
    return mujoco.MjModel.from_xml_string(
        XML.replace("{dt}", repr(dt)).replace("{tc}", repr(2 * dt))
    )


#: A lift-off both models can be asked about: the hoop centre 1 mm above
#: where it rests. (MuJoCo's soft contact lets go for microseconds at the
#: reference's step at 5 s, where the rigid model slips on the ground:
#: "no contact" is no lift-off there.)
RISE = 1e-3


def first_liftoff(dt: float, t_end: float = 6.0) -> float | None:
    """The first time the hoop centre is RISE above its rest height."""
    m = model(dt)
    d = mujoco.MjData(m)
    for _ in range(200):  # settle into the soft contact at rest
        mujoco.mj_step(m, d)
    mujoco.mj_resetData(m, d)
    d.qpos[1] = 0.0
    mujoco.mj_forward(m, d)
    z_rest = None
    sub = max(1, round(CTRL_DT / dt))
    for k in range(int(round(t_end / CTRL_DT))):
        d.ctrl[0] = reference(k * CTRL_DT)
        for _ in range(sub):
            mujoco.mj_step(m, d)
            if z_rest is None and d.time >= 0.5:
                z_rest = d.qpos[1]
            if z_rest is not None and d.qpos[1] > z_rest + RISE:
                return d.time
    return None


def our_liftoff() -> float:
    """wheelbot's first time with the hoop centre RISE above the ground."""
    r = wheelbot.simulate(P, reference="vertical-jump", t_end=6.0, output_interval=1e-5)
    return float(r.t[np.argmax(r["y"] > RISE)])


def mj_runs(dt: float, n: int, t_end: float = 8.0) -> float:
    """Wall seconds of n whole runs batched on every core."""
    b = Batch(model(dt), n, CORES)
    ctrl = b.bind("ctrl")
    sub = max(1, round(CTRL_DT / dt))
    t0 = time.perf_counter()
    for k in range(int(round(t_end / CTRL_DT))):
        ctrl[:, 0] = reference(k * CTRL_DT)
        b.step(nstep=sub)
    return time.perf_counter() - t0


def mj_env_steps(dt: float, n: int, steps: int = 800) -> float:
    """Wall seconds of `steps` 10 ms control steps of n simulations."""
    b = Batch(model(dt), n, CORES)
    ctrl = b.bind("ctrl")
    sub = max(1, round(0.01 / dt))
    t0 = time.perf_counter()
    for k in range(steps):
        ctrl[:, 0] = reference(k * 0.01)
        b.step(nstep=sub)
    return time.perf_counter() - t0


def main() -> None:
    ours = our_liftoff()
    print(f"wheelbot: hoop centre {RISE * 1e3:.0f} mm up at {ours:.6f} s (full model, rtol 1e-9;"
          f" lift-off {wheelbot.simulate(P, reference='vertical-jump').summary['liftoff_time']:.6f} s)")
    dt, chosen = 1e-3, None
    while dt >= 1e-6:
        t = first_liftoff(dt)
        err = "no lift-off" if t is None else f"{(t - ours) * 1e3:+.2f} ms"
        print(f"  MuJoCo dt = {dt:.3g} s: first lift-off {t if t is None else round(t, 6)} ({err})")
        if t is not None and abs(t - ours) <= 1e-3:
            chosen = dt
            break
        dt /= 2
    if chosen is None:
        print("no MuJoCo time step down to 1e-6 s gives the lift-off within 1 ms")
        return
    n = 64
    mj = min(mj_runs(chosen, n) for _ in range(2))
    wb = min(_timed(lambda: wheelbot.batch([P] * n, reference="vertical-jump")) for _ in range(2))
    print(f"whole 8 s runs, {n} on {CORES} threads: wheelbot.batch {n / wb:.0f} runs/s, "
          f"mjbatch at dt = {chosen:.3g} s {n / mj:.0f} runs/s: x{mj / wb:.1f}")
    m = model(chosen)
    d = mujoco.MjData(m)
    d.ctrl[0] = -2.0
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep=16000)
    raw = time.perf_counter() - t0
    print(f"  (one MuJoCo run's 16000 steps alone, one thread, no control updates: {raw * 1e3:.1f} ms"
          f" = {1 / raw:.0f} runs/s per core; one wheelbot run: {wb / n * CORES * 1e3:.2f} ms of a core)")
    n = 1000
    mj = mj_env_steps(chosen, n)
    bs = wheelbot.BatchSim(n, P, dt=0.01)
    acts = [np.full(n, float(reference(k * 0.01))) for k in range(800)]
    t0 = time.perf_counter()
    for a in acts:
        bs.step(a)
    wb = time.perf_counter() - t0
    print(f"10 ms control steps, {n} simulations x 800: BatchSim {n * 800 / wb:.0f} steps/s, "
          f"mjbatch at dt = {chosen:.3g} s {n * 800 / mj:.0f} steps/s: x{mj / wb:.1f}")


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
