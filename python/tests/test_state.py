"""Saved states, copies and pickles of a Sim continue exactly as the
original does; states of other simulators or corrupt ones are refused."""

import copy
import pickle

import numpy as np
import pytest

import wheelbot


def run(sim, actions, h=0.01):
    return np.array([sim.step(a, h) for a in actions])


def swing(n, k0=0):
    return [-0.05 * (k0 + k) if k0 + k < 520 else 200.0 for k in range(n)]


def test_state_copy_and_pickle_continue_identically():
    sim = wheelbot.Sim(wheelbot.Params(mu=0.7))
    run(sim, swing(530))  # into the first flight
    state = sim.get_state()
    assert state[:8] == b"WPFMUST\0"
    twins = [sim.copy(), copy.copy(sim), copy.deepcopy(sim), pickle.loads(pickle.dumps(sim)),
             wheelbot.Sim.from_state(state)]
    restored = wheelbot.Sim(wheelbot.Params(mu=0.7))
    restored.set_state(state)
    twins.append(restored)
    ahead = run(sim, swing(200, 530))
    assert sim.landing_time is not None  # the continuation lands
    for tw in twins:
        assert np.array_equal(run(tw, swing(200, 530)), ahead)
        assert tw.liftoff_time == sim.liftoff_time and tw.figures == sim.figures
    # Going back: set_state rewinds the original too.
    sim.set_state(state)
    assert np.array_equal(run(sim, swing(200, 530)), ahead)


def test_foreign_and_corrupt_states_are_refused_and_change_nothing():
    sim = wheelbot.Sim()
    run(sim, swing(50))
    good = sim.get_state()
    before = sim.get_state()
    other = wheelbot.Sim(wheelbot.Params(mu=0.9)).get_state()
    bad = bytearray(good)
    bad[-3] ^= 0x10
    for s, what in [(other, "other parameters"), (bytes(bad), "checksum"),
                    (good[:-1], "truncated"), (good + b"\0", "after its payload"),
                    (b"", "bad magic"), (b"x" * 100, "bad magic")]:
        with pytest.raises(wheelbot.StateError, match=what):
            sim.set_state(s)
        assert sim.get_state() == before
