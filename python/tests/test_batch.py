"""batch and BatchSim: every row equals a single run, per-simulation
parameters equal single simulators with those parameters, the thread count
changes nothing, and Ctrl-C stops a long batch."""

import _thread
import threading

import numpy as np
import pytest

import wheelbot

COLUMNS = ["liftoff_time", "landing_time", "apex_y", "apex_body_lengths",
           "max_apex_body_lengths", "jumps", "landings", "end_time"]


def nan_none(x):
    return np.nan if x is None else x


@pytest.mark.parametrize("reference", ["vertical-jump", "horizontal-jump"])
def test_batch_rows_equal_single_runs(reference):
    mus = np.linspace(0.3, 1.0, 5)
    cols = {"mu": mus, "e_n": 0.4, "contact_model": np.array([1, 1, 0, 1, 0])}
    b = wheelbot.batch(cols, reference=reference, threads=2)
    assert b["error"] == [None] * 5
    for i, mu in enumerate(mus):
        p = wheelbot.Params(mu=mu, e_n=0.4, contact_model=int(cols["contact_model"][i]))
        s = wheelbot.simulate(p, reference=reference).summary
        for c in COLUMNS:
            want = nan_none(s[c])
            assert np.array_equal(b[c][i], want, equal_nan=True), (i, c, b[c][i], want)
        landed = [f["distance"] for f in s["flights"] if f["distance"] is not None]
        assert b["distance"][i] == (sum(landed) if landed else np.nan) or not landed


def test_batch_is_the_same_on_any_thread_count_and_from_a_list():
    ps = [wheelbot.Params(m_p=m) for m in np.linspace(0.1, 0.15, 6)]
    one = wheelbot.batch(ps, threads=1)
    two = wheelbot.batch(ps, threads=2)
    cols = wheelbot.batch({"m_p": [p.m_p for p in ps]})
    for c in COLUMNS + ["score", "distance"]:
        assert np.array_equal(one[c], two[c], equal_nan=True), c
        assert np.array_equal(one[c], cols[c], equal_nan=True), c


def test_early_stopping_objective_keeps_the_first_flight():
    full = wheelbot.batch([wheelbot.Params()], objective="total-distance")
    first = wheelbot.batch([wheelbot.Params()], objective="first-apex")
    for c in ["liftoff_time", "landing_time", "apex_y", "apex_body_lengths"]:
        assert first[c][0] == full[c][0], c
    assert first["end_time"][0] < full["end_time"][0]
    assert first["score"][0] == first["apex_body_lengths"][0]


def test_batchsim_per_simulation_parameters_equal_single_sims():
    n = 40
    rng = np.random.default_rng(5)
    mus = rng.uniform(0.2, 1.0, n)
    m_ps = rng.uniform(0.1, 0.14, n)
    bs = wheelbot.BatchSim(n, params={"mu": mus, "m_p": m_ps}, dt=0.01, threads=2)
    sims = [wheelbot.Sim(wheelbot.Params(mu=mus[i], m_p=m_ps[i]), dt=0.01) for i in range(n)]
    for k in range(700):
        a = np.where(np.arange(n) % 2 == 0, -0.02 * k, 0.3 * k) if k < 500 else \
            rng.uniform(-200, 200, n)
        obs = bs.step(a)
        assert obs is bs.obs or np.shares_memory(obs, bs.obs)
        for i in (0, 7, 21, n - 1):
            assert np.array_equal(obs[i], sims[i].step(a[i])), (k, i)
    # The figures are each Sim's.
    for i in (0, 7, 21, n - 1):
        assert np.array_equal(bs.figures[i], np.array(sims[i].figures), equal_nan=True)
    assert (bs.obs[:, wheelbot.OUTPUTS.index("jumps")] > 0).any()


def test_batchsim_reset_of_a_subset_and_states():
    bs = wheelbot.BatchSim(6, dt=0.01)
    clock = 0.0
    for k in range(100):
        bs.step(np.full(6, -0.1 * k))
        clock += 0.01  # the master's clock, as an FMU's master keeps it
    before = bs.obs.copy()
    bs.reset([1, 4])
    t = wheelbot.OUTPUTS.index("time")
    assert list(bs.obs[:, t]) == [clock, 0.0, clock, clock, 0.0, clock]
    assert np.array_equal(bs.obs[[0, 2, 3, 5]], before[[0, 2, 3, 5]])
    fresh = wheelbot.BatchSim(1, dt=0.01)
    assert np.array_equal(bs.obs[1], fresh.obs[0])
    # A state moves between simulators of the same parameters.
    s = bs.get_state(0)
    bs.set_state(4, s)
    assert np.array_equal(bs.obs[4], bs.obs[0])
    sim = wheelbot.Sim.from_state(s)
    bs.step(np.full(6, 3.0))
    assert np.array_equal(sim.step(3.0), bs.obs[0])
    # New parameters for the reset ones.
    bs.reset(np.array([False, True, False, False, False, False]), params=wheelbot.Params(mu=0.9))
    assert bs.params(1).mu == 0.9 and bs.params(0).mu == wheelbot.Params().mu


def test_ctrl_c_stops_a_long_batch_with_keyboard_interrupt():
    # 20000 whole runs take tens of seconds; an interrupt after 0.3 s
    # (what Ctrl-C raises: _thread.interrupt_main) stops it.
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            wheelbot.batch({"mu": np.linspace(0.2, 1.0, 20000)}, threads=2)
    finally:
        timer.cancel()
    # The package still works afterwards.
    assert wheelbot.batch([wheelbot.Params()], t_end=1.0)["end_time"][0] == 1.0
