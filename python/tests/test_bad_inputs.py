"""Wrong calls: each raises its named exception with a message that says
what is wrong, and leaves the simulator exactly as it was (its saved state
and its observations unchanged). Nothing crashes the interpreter."""

import numpy as np
import pytest

import wheelbot
from wheelbot import (InputError, InputTypeError, ParameterError, ReferenceTableError,
                      SimulationEnded, SimulationError, StateError, WheelbotError)


@pytest.fixture
def sim():
    s = wheelbot.Sim(dt=0.01)
    for k in range(30):
        s.step(-0.1 * k)
    return s


@pytest.fixture
def bs():
    b = wheelbot.BatchSim(4, dt=0.01)
    for k in range(30):
        b.step(np.full(4, -0.1 * k))
    return b


OTHER = wheelbot.Sim(wheelbot.Params(mu=0.9)).get_state()

SIM_CALLS = [
    ("NaN action", lambda s: s.step(float("nan")), InputError, "must be finite, got NaN"),
    ("infinite action", lambda s: s.step(float("inf")), InputError, "must be finite"),
    ("no action", lambda s: s.step(), InputError, "needs an action: `psi_dot_ref`"),
    ("string action", lambda s: s.step("fast"), InputTypeError, "action: expected a number"),
    ("zero step", lambda s: s.step(1.0, 0.0), InputError, "positive and finite, got 0"),
    ("negative step", lambda s: s.step(1.0, -1e-3), InputError, "positive and finite"),
    ("NaN step", lambda s: s.step(1.0, float("nan")), InputError, "positive and finite"),
    ("out of the wrong length", lambda s: s.step(1.0, 0.01, np.zeros(3)), InputError,
     "expected 26 float64 values"),
    ("out of the wrong dtype", lambda s: s.step(1.0, 0.01, np.zeros(26, np.float32)), InputTypeError,
     "1-D float64"),
    ("state of another parameter set", lambda s: s.set_state(OTHER), StateError,
     "other parameters"),
    ("state that is not bytes", lambda s: s.set_state(3), TypeError, ""),
    ("garbage state", lambda s: s.set_state(b"\x00" * 64), StateError, "bad magic"),
]


@pytest.mark.parametrize("what, call, exc, msg", SIM_CALLS, ids=[c[0] for c in SIM_CALLS])
def test_sim_refusals_change_nothing(sim, what, call, exc, msg):
    before = (sim.get_state(), sim.time, sim.outputs)
    with pytest.raises(exc, match=msg):
        call(sim)
    assert (sim.get_state(), sim.time, sim.outputs) == before
    sim.step(1.0)  # and it goes on


BATCH_CALLS = [
    ("actions of the wrong shape", lambda b: b.step(np.zeros(3)), InputError,
     r"expected shape \(4,\)"),
    ("actions of two dimensions", lambda b: b.step(np.zeros((4, 1))), InputError,
     r"expected shape \(4,\)"),
    ("a NaN among the actions", lambda b: b.step(np.array([0.0, 1.0, np.nan, 2.0])), InputError,
     r"actions\[2\] must be finite"),
    ("complex actions", lambda b: b.step(np.zeros(4, complex)), InputTypeError,
     "real numbers"),
    ("bool actions", lambda b: b.step(np.zeros(4, bool)), InputTypeError, "real numbers"),
    ("string actions", lambda b: b.step(["a", "b", "c", "d"]), InputTypeError, "real numbers"),
    ("object actions", lambda b: b.step(np.array([None] * 4, dtype=object)), InputTypeError,
     "real numbers"),
    ("no actions", lambda b: b.step(), InputError, "needs actions"),
    ("a NaN step", lambda b: b.step(np.zeros(4), float("nan")), InputError, "positive"),
    ("reset of an index out of range", lambda b: b.reset([7]), InputError, "out of range"),
    ("reset by a mask of the wrong length", lambda b: b.reset(np.ones(3, bool)), InputError,
     r"shape \(4,\)"),
    ("reset by floats", lambda b: b.reset(np.array([0.5])), InputTypeError, "indices"),
    ("reset with a bad parameter", lambda b: b.reset([1], params={"m_o": -1.0}),
     ParameterError, r"params\[0\]: parameter `m_o`: must be within"),
    ("state of another parameter set", lambda b: b.set_state(0, OTHER), StateError,
     "other parameters"),
    ("state index out of range", lambda b: b.get_state(4), InputError, "out of range"),
]


@pytest.mark.parametrize("what, call, exc, msg", BATCH_CALLS, ids=[c[0] for c in BATCH_CALLS])
def test_batchsim_refusals_change_nothing(bs, what, call, exc, msg):
    before = ([bs.get_state(i) for i in range(4)], bs.obs.copy())
    with pytest.raises(exc, match=msg):
        call(bs)
    assert [bs.get_state(i) for i in range(4)] == before[0]
    assert np.array_equal(bs.obs, before[1])
    bs.step(np.ones(4))


MAKE_CALLS = [
    ("negative mass", lambda: wheelbot.Params(m_o=-1.0), ParameterError,
     r"parameter `m_o`: must be within \[1e-6, 1e4\], got -1"),
    ("NaN parameter", lambda: wheelbot.Params(mu=float("nan")), ParameterError,
     "parameter `mu`: must be within"),
    ("infinite parameter", lambda: wheelbot.Params(g=float("inf")), ParameterError,
     "parameter `g`"),
    ("unknown parameter", lambda: wheelbot.Params(mass=1.0), ParameterError,
     "unknown parameter `mass`; known: m_o, m_p"),
    ("an output as a parameter", lambda: wheelbot.Params(x=1.0), ParameterError,
     "not a parameter of a run"),
    ("the reference as a parameter", lambda: wheelbot.Params(reference=1), ParameterError,
     "`reference=` argument"),
    ("a float for an Integer", lambda: wheelbot.Params(contact_model=1.0), ParameterError,
     "is an Integer"),
    ("a bool for a Real", lambda: wheelbot.Params(mu=True), ParameterError, "not a bool"),
    ("a string for a Real", lambda: wheelbot.Params(mu="0.5"), ParameterError, "is a Real"),
    ("l_p longer than R", lambda: wheelbot.Params(l_p=0.1), ParameterError, "shorter than R"),
    ("unknown reference", lambda: wheelbot.simulate(reference="moon-jump"), ReferenceTableError,
     "moon-jump"),
    ("knots of the wrong shape", lambda: wheelbot.simulate(reference=np.zeros((3, 3))),
     ReferenceTableError, r"\(n, 2\)"),
    ("knots going back in time", lambda: wheelbot.simulate(reference=[[0, 0], [2, 1], [1, 1]]),
     ReferenceTableError, "reference table"),
    ("t_end too long", lambda: wheelbot.simulate(t_end=1e9), InputError, "t_end"),
    ("grid too fine", lambda: wheelbot.simulate(output_interval=1e-9), InputError,
     "output_interval"),
    ("params of the wrong type", lambda: wheelbot.Sim(params={"mu": 0.5}), InputTypeError,
     "expected a wheelbot.Params"),
    ("batch columns of unequal length", lambda: wheelbot.batch({"mu": [0.1, 0.2], "e_n": [0.1]}),
     InputError, "values"),
    ("batch row with a bad value", lambda: wheelbot.batch({"mu": [0.5, -1.0]}), ParameterError,
     r"params\[1\]: parameter `mu`"),
    ("unknown objective", lambda: wheelbot.batch(objective="height"), InputError, "objective"),
    ("zero threads", lambda: wheelbot.batch(threads=0), InputError, "threads"),
    ("zero simulators", lambda: wheelbot.BatchSim(0), InputError, "n must be"),
    ("a Sim from garbage", lambda: wheelbot.Sim.from_state(b"nope"), StateError, "bad magic"),
]


@pytest.mark.parametrize("what, call, exc, msg", MAKE_CALLS, ids=[c[0] for c in MAKE_CALLS])
def test_bad_construction_raises(what, call, exc, msg):
    with pytest.raises(exc, match=msg) as e:
        call()
    if exc is not TypeError:
        assert isinstance(e.value, WheelbotError)


def test_calls_after_an_error_and_after_the_end():
    sim = wheelbot.Sim(wheelbot.Params(contact_model=0), reference="vertical-jump")
    with pytest.raises(InputError, match="follows its reference"):
        sim.step(1.0)
    while not sim.terminated:
        sim.step(None, 0.05)
    end = sim.get_state()
    with pytest.raises(SimulationEnded, match="ended at the first landing"):
        sim.step(None)
    assert issubclass(SimulationEnded, SimulationError)
    assert sim.get_state() == end
    sim.reset()
    assert sim.time == 0.0 and not sim.terminated


def test_a_model_failure_is_a_simulation_error_and_changes_nothing():
    # Ten integrator steps of at most 1 ms cannot cover a 0.5 s step.
    sim = wheelbot.Sim(wheelbot.Params(max_steps=10, h_max=1e-3))
    with pytest.raises(wheelbot.StepBudgetError, match="max_steps = 10"):
        sim.step(-30.0, 0.5)
    # It stands where it got to, and goes on in smaller steps.
    assert 0.0 < sim.time < 0.5
    sim.step(0.0, 1e-3)
