"""The tolerance from the master (issue 17): fmi2SetupExperiment's
tolerance becomes rtol unless rtol was set, and the FMU says at fmi2OK
which tolerance it integrates with and why. OMSimulator passes 1e-4 by
default: the first flight barely moves, the bounces after it do."""

import ctypes as C

import pytest

from fmi2_ctypes import Binary, fmi2OK, fmi2Warning, reals, vrs


@pytest.fixture
def fmu(unpacked):
    md, so = unpacked
    b = Binary(so)
    b.vr = {v.name: v.valueReference for v in md.modelVariables}
    b.guid = md.guid.encode()
    return b


def setup(b, tolerance=None, rtol=None):
    """Instantiated, rtol set if given, the experiment set up; then in
    Initialization Mode."""
    c = b.instantiate(b.guid)
    assert c
    if rtol is not None:
        assert b.fmi2SetReal(c, vrs(b.vr["rtol"]), 1, reals(rtol)) == fmi2OK
    defined = 0 if tolerance is None else 1
    status = b.fmi2SetupExperiment(c, defined, tolerance or 0.0, 0.0, 0, 0.0)
    assert b.fmi2EnterInitializationMode(c) == fmi2OK
    return c, status


def rtol_of(b, c):
    """rtol as the instance holds it (readable from Initialization Mode on)."""
    x = reals(0.0)
    assert b.fmi2GetReal(c, vrs(b.vr["rtol"]), 1, x) == fmi2OK
    return x[0]


def info(b, call):
    return [m[4] for m in b.messages if m[2] == fmi2OK and m[4].startswith(call)]


def test_the_masters_tolerance_is_rtol_and_said_at_fmi2ok(fmu):
    c, status = setup(fmu, tolerance=1e-4)
    assert status == fmi2OK
    assert rtol_of(fmu, c) == 1e-4
    said = info(fmu, "fmi2SetupExperiment")
    assert len(said) == 1 and "rtol = 1e-4" in said[0] and "master's tolerance" in said[0], said
    assert fmu.fmi2ExitInitializationMode(c) == fmi2OK
    said = info(fmu, "fmi2ExitInitializationMode")
    assert said == ["fmi2ExitInitializationMode: integrating with rtol = 1e-4"], said
    fmu.fmi2FreeInstance(C.c_void_p(c))


def test_without_a_tolerance_the_default_is_said(fmu):
    c, status = setup(fmu)
    assert status == fmi2OK and rtol_of(fmu, c) == 1e-9
    said = info(fmu, "fmi2SetupExperiment")
    assert len(said) == 1 and "default" in said[0] and "toleranceDefined = false" in said[0], said
    fmu.fmi2FreeInstance(C.c_void_p(c))


def test_an_rtol_set_explicitly_wins_and_is_said(fmu):
    c, status = setup(fmu, tolerance=1e-4, rtol=1e-7)
    assert status == fmi2OK and rtol_of(fmu, c) == 1e-7
    said = info(fmu, "fmi2SetupExperiment")
    assert len(said) == 1 and "set through fmi2SetReal" in said[0] and "1e-4" in said[0], said
    fmu.fmi2ExitInitializationMode(c)
    assert info(fmu, "fmi2ExitInitializationMode") == [
        "fmi2ExitInitializationMode: integrating with rtol = 1e-7 (set through fmi2SetReal)"]
    fmu.fmi2FreeInstance(C.c_void_p(c))


def test_a_tolerance_outside_rtols_range_is_brought_in_with_a_warning(fmu):
    c, status = setup(fmu, tolerance=0.5)
    assert status == fmi2Warning and rtol_of(fmu, c) == 1e-2
    fmu.fmi2FreeInstance(C.c_void_p(c))


def test_omsimulators_default_moves_the_bounces_not_the_first_flight(fmu_path):
    """fmpy with OMSimulator's default tolerance against the FMU's own: the
    first lift-off agrees to the looser tolerance, the hoop's height late
    in the chaotic bounce sequence does not (issue 17: 0.21 m at 8 s)."""
    from fmpy import simulate_fmu

    runs = {tol: simulate_fmu(fmu_path, start_values={"reference": 1}, relative_tolerance=tol,
                              output=["y", "liftoff_time"], output_interval=1e-3)
            for tol in (1e-9, 1e-4)}
    fine, coarse = runs[1e-9], runs[1e-4]
    assert abs(fine["liftoff_time"][-1] - coarse["liftoff_time"][-1]) < 1e-3
    late = abs(fine["y"] - coarse["y"])[-1000:].max()
    assert late > 0.01, f"the bounces at 1e-4 and 1e-9 agree to {late} m: the tolerance would not matter"
