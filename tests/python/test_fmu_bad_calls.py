"""Calls in the wrong order and bad values, straight through ctypes: each
gets fmi2Error and a log message naming the problem, changes nothing, and
the instance keeps working."""

import ctypes as C
import math

import pytest

from fmi2_ctypes import (
    Binary, fmi2Discard, fmi2Error, fmi2LastSuccessfulTime, fmi2ModelExchange, fmi2OK, fmi2Terminated,
    ints, reals, vrs,
)


@pytest.fixture
def fmu(unpacked):
    md, so = unpacked
    b = Binary(so)
    b.md = md
    b.vr = {v.name: v.valueReference for v in md.modelVariables}
    b.guid = md.guid.encode()
    return b


def get_real(b, c, name):
    x = reals(0.0)
    assert b.fmi2GetReal(c, vrs(b.vr[name]), 1, x) == fmi2OK
    return x[0]


def initialized(b, reference=1, contact_model=None):
    c = b.instantiate(b.guid)
    assert c
    assert b.fmi2SetInteger(c, vrs(b.vr["reference"]), 1, ints(reference)) == fmi2OK
    if contact_model is not None:
        assert b.fmi2SetInteger(c, vrs(b.vr["contact_model"]), 1, ints(contact_model)) == fmi2OK
    assert b.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == fmi2OK
    assert b.fmi2EnterInitializationMode(c) == fmi2OK
    assert b.fmi2ExitInitializationMode(c) == fmi2OK
    return c


def last_error(b):
    errs = b.errors()
    assert errs, "an fmi2Error must be logged"
    return errs[-1][4]


def test_instantiate_refuses_bad_arguments(fmu):
    assert not fmu.instantiate(b"{not-the-guid}")
    assert "GUID" in last_error(fmu)
    assert not fmu.instantiate(fmu.guid, fmu_type=fmi2ModelExchange)
    assert "Co-Simulation" in last_error(fmu)
    assert not fmu.instantiate(fmu.guid, name=b"")
    assert not fmu.instantiate(fmu.guid, callbacks=False)
    assert not fmu.instantiate(None)


def test_logger_gets_environment_and_instance_name(fmu):
    name = b"wheel %s %n 100%"  # printf conversions in a name must stay text
    c = fmu.instantiate(fmu.guid, name=name)
    assert fmu.fmi2DoStep(c, 0.0, 1e-3, 1) == fmi2Error
    env, inst, status, cat, text = fmu.messages[-1]
    assert env == 0xE0E0 and inst == name.decode() and cat == "logStatusError"
    assert "fmi2DoStep" in text and "Instantiated" in text
    fmu.fmi2FreeInstance(c)


def test_calls_in_the_wrong_state(fmu):
    c = fmu.instantiate(fmu.guid)
    x = reals(0.0)
    assert fmu.fmi2ExitInitializationMode(c) == fmi2Error
    assert fmu.fmi2DoStep(c, 0.0, 1e-3, 1) == fmi2Error
    assert fmu.fmi2GetReal(c, vrs(fmu.vr["x"]), 1, x) == fmi2Error
    assert fmu.fmi2Terminate(c) == fmi2Error
    assert fmu.fmi2EnterInitializationMode(c) == fmi2OK
    assert fmu.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == fmi2Error
    assert fmu.fmi2EnterInitializationMode(c) == fmi2Error
    assert fmu.fmi2ExitInitializationMode(c) == fmi2OK
    assert fmu.fmi2SetReal(c, vrs(fmu.vr["m_p"]), 1, reals(0.2)) == fmi2Error  # fixed parameter
    assert "fixed" in last_error(fmu)
    assert fmu.fmi2CancelStep(c) == fmi2Error
    fmu.fmi2FreeInstance(c)


def test_null_and_stale_components_are_refused(fmu):
    x = reals(0.0)
    assert fmu.fmi2DoStep(None, 0.0, 1e-3, 1) == fmi2Error
    assert fmu.fmi2GetReal(None, vrs(0), 1, x) == fmi2Error
    c = initialized(fmu)
    fmu.fmi2FreeInstance(c)
    assert fmu.fmi2DoStep(c, 0.0, 1e-3, 1) == fmi2Error  # freed: not dereferenced
    fmu.fmi2FreeInstance(c)  # a second free is harmless
    assert fmu.fmi2GetReal(C.c_void_p(0x1234), vrs(0), 1, x) == fmi2Error


def test_bad_values_are_refused_and_change_nothing(fmu):
    c = initialized(fmu)
    vx, vref = fmu.vr["x"], fmu.vr["psi_dot_ref"]
    before = get_real(fmu, c, "psi_dot_ref")
    for bad in [math.nan, math.inf, -math.inf]:
        assert fmu.fmi2SetReal(c, vrs(vref), 1, reals(bad)) == fmi2Error
        assert "psi_dot_ref" in last_error(fmu)
    # All or nothing: the good first value of a bad pair is not applied.
    assert fmu.fmi2SetReal(c, vrs(vref, fmu.vr["tau_cmd"]), 2, reals(3.0, math.nan)) == fmi2Error
    assert get_real(fmu, c, "psi_dot_ref") == before
    assert fmu.fmi2SetReal(c, vrs(vx), 1, reals(1.0)) == fmi2Error
    assert "output" in last_error(fmu)
    assert fmu.fmi2GetReal(c, vrs(99999), 1, reals(0.0)) == fmi2Error
    assert "99999" in last_error(fmu)
    assert fmu.fmi2GetReal(c, vrs(fmu.vr["phase"]), 1, reals(0.0)) == fmi2Error  # an Integer
    assert "Integer" in last_error(fmu)
    assert fmu.fmi2GetInteger(c, vrs(vx), 1, ints(0)) == fmi2Error  # a Real
    assert fmu.fmi2GetReal(c, None, 1, reals(0.0)) == fmi2Error
    assert fmu.fmi2GetReal(c, vrs(vx), 1, None) == fmi2Error
    assert fmu.fmi2GetBoolean(c, vrs(0), 1, ints(0)) == fmi2Error
    assert fmu.fmi2GetReal(c, None, 0, None) == fmi2OK  # nothing asked, nothing wrong
    names = (C.c_char_p * 1)(b"logNoSuchThing")
    assert fmu.fmi2SetDebugLogging(c, 1, 1, names) == fmi2Error
    # The instance still steps as if nothing had happened.
    assert fmu.fmi2DoStep(c, 0.0, 1e-3, 1) == fmi2OK
    fmu.fmi2FreeInstance(c)


def test_do_step_checks_time_and_step_size(fmu):
    c = initialized(fmu)
    assert fmu.fmi2DoStep(c, 0.0, 0.0, 1) == fmi2Error
    assert fmu.fmi2DoStep(c, 0.0, -1e-3, 1) == fmi2Error
    assert fmu.fmi2DoStep(c, 0.0, math.nan, 1) == fmi2Error
    assert fmu.fmi2DoStep(c, 0.5, 1e-3, 1) == fmi2Error
    assert "currentCommunicationPoint" in last_error(fmu)
    assert fmu.fmi2DoStep(c, 0.0, 1e-3, 1) == fmi2OK
    assert get_real(fmu, c, "psi_dot_target") == -2.0 * 1e-3  # the profile -2t, once, at t = 1 ms
    fmu.fmi2FreeInstance(c)


def test_bad_parameter_is_named_at_exit_initialization(fmu):
    c = fmu.instantiate(fmu.guid)
    assert fmu.fmi2SetReal(c, vrs(fmu.vr["l_p"]), 1, reals(0.2)) == fmi2OK  # longer than R
    assert fmu.fmi2EnterInitializationMode(c) == fmi2OK
    assert fmu.fmi2ExitInitializationMode(c) == fmi2Error
    assert "l_p" in last_error(fmu)
    # Still in Initialization Mode: correct it and go on.
    assert fmu.fmi2SetReal(c, vrs(fmu.vr["l_p"]), 1, reals(0.05)) == fmi2OK
    assert fmu.fmi2ExitInitializationMode(c) == fmi2OK
    fmu.fmi2FreeInstance(c)


def test_run_ends_at_the_landing_with_discard_and_terminated(fmu):
    c = initialized(fmu, contact_model=0)  # the paper's model ends there
    h, t, status = 1e-3, 0.0, fmi2OK
    for k in range(1, 10000):
        status = fmu.fmi2DoStep(c, t, h, 1)
        if status != fmi2OK:
            break
        t = k * h
    assert status == fmi2Discard
    term, last = ints(0), reals(0.0)
    assert fmu.fmi2GetBooleanStatus(c, fmi2Terminated, term) == fmi2OK and term[0] == 1
    assert fmu.fmi2GetRealStatus(c, fmi2LastSuccessfulTime, last) == fmi2OK
    landing = get_real(fmu, c, "landing_time")
    assert last[0] == landing and t < landing < t + h
    assert abs(get_real(fmu, c, "y")) < 1e-9 and get_real(fmu, c, "y_dot") < 0
    events = [m for m in fmu.messages if m[3] == "logEvents"]
    kinds = [e[4].split(" ")[0] for e in events]
    # The hoop centre circles the parabola of the centre of mass, so its
    # height can have more than one maximum (apex) in a flight.
    assert kinds[0] == "liftoff" and kinds[-1] == "landing", kinds
    assert set(kinds[1:-1]) == {"apex"}, kinds
    assert fmu.fmi2DoStep(c, last[0], h, 1) == fmi2Error  # nothing after the end
    assert fmu.fmi2Terminate(c) == fmi2OK
    fmu.fmi2FreeInstance(c)


def test_fmu_states_restore_and_refuse_foreign_buffers(fmu):
    c = initialized(fmu)
    for k in range(100):
        assert fmu.fmi2DoStep(c, k * 1e-3, 1e-3, 1) == fmi2OK
    s = C.c_void_p()
    assert fmu.fmi2GetFMUstate(c, C.byref(s)) == fmi2OK and s
    size = C.c_size_t()
    assert fmu.fmi2SerializedFMUstateSize(c, s, C.byref(size)) == fmi2OK
    buf = C.create_string_buffer(size.value)
    assert fmu.fmi2SerializeFMUstate(c, s, buf, size.value) == fmi2OK
    assert fmu.fmi2SerializeFMUstate(c, s, buf, size.value - 1) == fmi2Error  # too small
    for k in range(100, 150):
        assert fmu.fmi2DoStep(c, k * 1e-3, 1e-3, 1) == fmi2OK
    x_ahead = get_real(fmu, c, "x")
    # Restore the live state, and a deserialized copy: both continue alike.
    assert fmu.fmi2SetFMUstate(c, s) == fmi2OK
    for k in range(100, 150):
        assert fmu.fmi2DoStep(c, k * 1e-3, 1e-3, 1) == fmi2OK
    assert get_real(fmu, c, "x") == x_ahead
    s2 = C.c_void_p()
    assert fmu.fmi2DeSerializeFMUstate(c, buf.raw, size.value, C.byref(s2)) == fmi2OK
    assert fmu.fmi2SetFMUstate(c, s2) == fmi2OK
    for k in range(100, 150):
        assert fmu.fmi2DoStep(c, k * 1e-3, 1e-3, 1) == fmi2OK
    assert get_real(fmu, c, "x") == x_ahead
    # Corrupt, truncated and foreign buffers; bogus state pointers.
    raw = bytearray(buf.raw)
    raw[len(raw) // 2] ^= 0x10
    s3 = C.c_void_p()
    assert fmu.fmi2DeSerializeFMUstate(c, bytes(raw), len(raw), C.byref(s3)) == fmi2Error
    assert "corrupt" in last_error(fmu)
    assert fmu.fmi2DeSerializeFMUstate(c, buf.raw[:10], 10, C.byref(s3)) == fmi2Error
    assert fmu.fmi2DeSerializeFMUstate(c, b"\x00" * 256, 256, C.byref(s3)) == fmi2Error
    assert not s3
    assert fmu.fmi2SetFMUstate(c, C.c_void_p(0xDEAD0)) == fmi2Error
    assert fmu.fmi2FreeFMUstate(c, C.byref(s)) == fmi2OK and not s
    assert fmu.fmi2FreeFMUstate(c, C.byref(s2)) == fmi2OK
    assert fmu.fmi2SetFMUstate(c, C.c_void_p(0)) == fmi2Error
    assert get_real(fmu, c, "x") == x_ahead  # nothing changed by the refusals
    fmu.fmi2FreeInstance(c)


def test_unsupported_functions_answer_error(fmu):
    c = initialized(fmu)
    assert fmu.fmi2GetDirectionalDerivative(c, vrs(0), 1, vrs(0), 1, reals(1.0), reals(0.0)) == fmi2Error
    assert "not supported" in last_error(fmu)
    fmu.fmi2FreeInstance(c)


def test_hardware_in_the_loop_needs_an_interface_and_never_crashes(fmu):
    c = fmu.instantiate(fmu.guid)
    assert fmu.fmi2SetInteger(c, vrs(fmu.vr["hil"]), 1, ints(1)) == fmi2OK
    assert fmu.fmi2EnterInitializationMode(c) == fmi2OK
    assert fmu.fmi2ExitInitializationMode(c) == fmi2Error
    assert "hil_interface" in last_error(fmu)
    # This machine's kernel has no CAN: opening the socket fails cleanly.
    fmu.lib.fmi2SetString.argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(C.c_char_p)]
    fmu.lib.fmi2GetString.argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(C.c_char_p)]
    names = (C.c_char_p * 1)(b"vcan9")
    assert fmu.lib.fmi2SetString(c, vrs(fmu.vr["hil_interface"]), 1, names) == fmi2OK
    back = (C.c_char_p * 1)()
    assert fmu.lib.fmi2GetString(c, vrs(fmu.vr["hil_interface"]), 1, back) == fmi2OK
    assert back[0] == b"vcan9"
    assert fmu.fmi2ExitInitializationMode(c) == fmi2Error
    assert "vcan9" in last_error(fmu)
    # Simulated again: fine.
    assert fmu.fmi2SetInteger(c, vrs(fmu.vr["hil"]), 1, ints(0)) == fmi2OK
    assert fmu.fmi2ExitInitializationMode(c) == fmi2OK
    m = ints(-1)
    assert fmu.fmi2GetInteger(c, vrs(fmu.vr["measured"]), 1, m) == fmi2OK and m[0] == 0
    fmu.fmi2FreeInstance(c)
