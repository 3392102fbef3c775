"""Sim.step is the FMU's fmi2DoStep: stepped with the same step sizes and
inputs as WheelPendulum.fmu through fmpy, every output is equal bit for bit
(events located inside the steps included), in each control mode."""

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard

import wheelbot

INTS = ("phase", "jumps", "landings")


class Fmu:
    def __init__(self, path, ints, reals):
        md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cmp")
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        for k, v in ints.items():
            self.s.setInteger([self.vr[k]], [v])
        for k, v in reals.items():
            self.s.setReal([self.vr[k]], [v])
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()
        self.reals = [n for n in wheelbot.OUTPUTS if n not in INTS and n != "time"]

    def step(self, t, h, inputs):
        for k, v in inputs.items():
            self.s.setReal([self.vr[k]], [v])
        try:
            self.s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            ended = False
        except FMICallException as e:
            assert e.status == fmi2Discard
            ended = True
        r = self.s.getReal([self.vr[n] for n in self.reals])
        i = self.s.getInteger([self.vr[n] for n in INTS])
        times = self.s.getReal([self.vr["liftoff_time"], self.vr["landing_time"]])
        return dict(zip(self.reals, r)) | dict(zip(INTS, i)), times, ended

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def compare(fmu, sim, schedule, action_name):
    t = 0.0
    events = 0
    for h, a in schedule:
        want, times, ended = fmu.step(t, h, {action_name: a} if action_name else {})
        out = sim.step(a if action_name else None, h)
        got = dict(zip(wheelbot.OUTPUTS, out))
        for n, v in want.items():
            assert got[n] == v, f"{n} at t = {t} + {h}: Sim {got[n]!r}, FMU {v!r}"
        assert [sim.liftoff_time or -1.0, sim.landing_time or -1.0] == times
        events += len(sim.events)
        t += h
        if ended:
            assert sim.terminated
            break
    return events


def schedule(seed, n, steps, lo, hi):
    rng = np.random.default_rng(seed)
    hs = rng.choice(steps, size=n)
    return list(zip(hs.tolist(), rng.uniform(lo, hi, size=n).tolist()))


def test_psi_dot_ref_input_with_varied_steps(fmu_path):
    # Swings that make the robot lift off, slip and land, at step sizes
    # from 0.5 ms to 20 ms.
    p = wheelbot.Params()
    sched = [(0.01, -2.0 * k * 0.01) for k in range(500)] + [(0.01, -40.0)] * 20
    sched += schedule(1, 300, [5e-4, 1e-3, 3.7e-3, 1e-2, 2e-2], 150.0, 200.0)
    fmu = Fmu(fmu_path, {"contact_model": 1}, {})
    try:
        events = compare(fmu, wheelbot.Sim(p), sched, "psi_dot_ref")
    finally:
        fmu.close()
    assert events > 5


def test_torque_mode(fmu_path):
    p = wheelbot.Params(control_mode=0)
    sched = schedule(2, 600, [1e-3, 1e-2, 2.5e-3], -0.376, 0.376)
    fmu = Fmu(fmu_path, {"control_mode": 0}, {})
    try:
        compare(fmu, wheelbot.Sim(p), sched, "tau_cmd")
    finally:
        fmu.close()


def test_driver_velocity_loop(fmu_path):
    p = wheelbot.Params(control_mode=2, mu=0.8)
    sched = schedule(3, 200, [1e-3, 2e-3, 5e-3], -30.0, 30.0)
    fmu = Fmu(fmu_path, {"control_mode": 2}, {"mu": 0.8})
    try:
        compare(fmu, wheelbot.Sim(p), sched, "psi_dot_ref")
    finally:
        fmu.close()


@pytest.mark.parametrize("contact_model", [0, 1])
def test_built_in_reference_to_the_landing(fmu_path, contact_model):
    p = wheelbot.Params(contact_model=contact_model)
    fmu = Fmu(fmu_path, {"reference": 1, "contact_model": contact_model}, {})
    sim = wheelbot.Sim(p, reference="vertical-jump")
    try:
        compare(fmu, sim, [(1e-3, None)] * 6500, None)
    finally:
        fmu.close()
    assert sim.liftoff_time is not None and sim.landing_time is not None
    assert sim.terminated == (contact_model == 0)
