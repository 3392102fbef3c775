"""Real SocketCAN (vcan0 in User-Mode Linux): the Tinymovr Python package
against our emulator, our HIL plant against the emulator at 1 kHz, and the
fault paths."""

import json
import subprocess

import can
import pytest
from conftest import PACE, PACE_OWN_MISSED, ROOT, hil_run, run_clean

HASH_3_1 = 0x3918582E


def test_tinymovr_studio_speaks_to_the_emulator(emulator):
    from tinymovr import destroy_router, init_router
    from tinymovr.config import create_device

    emulator()
    init_router(can.Bus, {"interface": "socketcan", "channel": "vcan0"})
    try:
        tm = create_device(node_id=1)
        assert tm.protocol_hash == HASH_3_1
        assert int(tm.controller.state) == 0  # IDLE at power-up
        assert int(tm.errors) == 0 and int(tm.controller.errors) == 0 and int(tm.motor.errors) == 0
        assert tm.calibrated
        tm.watchdog.timeout = 0.5
        tm.watchdog.enabled = True
        assert tm.watchdog.enabled
        tm.controller.velocity_mode()
        assert int(tm.controller.state) == 2 and int(tm.controller.mode) == 1  # CL_CONTROL, VELOCITY
        tm.controller.velocity.setpoint = 3000.0
        assert tm.controller.velocity.setpoint.magnitude == pytest.approx(3000.0)
        import time

        deadline = time.monotonic() + 3.0
        vel = 0.0
        while time.monotonic() < deadline:
            vel = tm.sensors.user_frame.velocity_estimate.magnitude
            if abs(vel - 3000.0) < 300.0:
                break
            time.sleep(0.05)
        # The velocity loop brings the pendulum to the set-point (a P loop
        # leaves a small error against gravity).
        assert abs(vel - 3000.0) < 300.0, vel
        assert abs(tm.controller.current.Iq_estimate.magnitude) < 10.0
        pos = tm.sensors.user_frame.position_estimate.magnitude
        assert pos > 0  # it turned the way the set-point says
        tm.controller.idle()
        assert int(tm.controller.state) == 0
    finally:
        destroy_router()


def simulated_liftoff(tmp_path):
    out = subprocess.run(
        [str(ROOT / "target" / "release" / "wheelbot"), "simulate", "--reference", "vertical-jump",
         "--out", str(tmp_path / "sim.csv"), "--summary-json", "-"],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)["liftoff_time"]


def test_hil_at_1_khz_keeps_pace_or_stops_in_idle_saying_it_fell_behind(emulator, tmp_path):
    # Inside UML one virtual CPU carries the emulator and the host, and
    # every system call goes through ptrace: a 1 kHz step (a set-point and
    # four reads) takes longer than 1 ms here, so the loop falls behind the
    # wall clock. With a bound of 20 ms the host must then stop, send IDLE
    # and say so (a run that fell behind used to end "ok").
    emu = emulator("--tick", "0.001")
    r, log, csv, wall = hil_run(tmp_path, "--watchdog", "1.0", "--step", "0.001", "--max-lateness", "0.02")
    s = json.loads(r.stdout)
    print("HIL at 1 kHz on vcan0 in UML:", json.dumps(s), f"wall {wall:.2f} s")
    assert s["firmware"] == "3.1.x"
    if r.returncode == 0:
        assert s["error"] is None and s["loop"]["lateness"]["max_us"] <= s["max_lateness"] * 1e6
    else:
        assert r.returncode == 1 and "fell behind" in r.stderr and "sent to IDLE" in r.stderr, r.stderr
    # The loop figures are printed whatever ended the run.
    assert "lateness p50" in r.stderr and "missed deadlines" in r.stderr, r.stderr
    assert s["steps"] >= 1
    # The host sent the driver to IDLE at the end.
    assert "state 0" in emu.stop()
    # python-can reads the candump log: every step wrote a velocity
    # set-point (ep 27) and read the estimates (RTR on eps 58, 59, 36, 21).
    msgs = list(can.CanutilsLogReader(str(log)))
    assert all(m.is_extended_id for m in msgs)
    writes = [m for m in msgs if not m.is_remote_frame and (m.arbitration_id & 0xFFF) == 27]
    reads = [m for m in msgs if m.is_remote_frame and (m.arbitration_id & 0xFFF) == 58]
    assert len(writes) >= s["steps"] and len(reads) >= s["steps"]
    assert all((m.arbitration_id >> 21) == 1 and ((m.arbitration_id >> 12) & 0xFF) == (HASH_3_1 & 0xFF) for m in writes)
    idle = [m for m in msgs if m.is_remote_frame and (m.arbitration_id & 0xFFF) == 43]
    assert idle and idle[-1].timestamp >= msgs[-1].timestamp - 1e-3


def test_hil_vertical_jump_at_200_hz_keeps_pace_and_jumps_as_simulated(emulator, tmp_path):
    # At the real-time priority, within a lateness bound of 15 ms (3 steps),
    # until a run keeps within two steps of its schedule (see run_clean).
    r, _, clean = run_clean(lambda: emulator("--tick", "0.001"), tmp_path, 0.005,
                            "--realtime", "--watchdog", "0.5", "--max-lateness", "0.015")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    print("HIL at 200 Hz on vcan0 in UML:", json.dumps(s))
    # The full contact model runs to --t-end (the paper's ended at the landing).
    assert s["error"] is None and s["liftoff_time"] is not None
    if not clean:
        # The host said how late it was (a step's wake-up or its set-point:
        # run_clean's test); the jump is not compared.
        loop = s["loop"]
        assert max(loop["lateness"]["max_us"], loop["setpoint_lateness"]["max_us"]) > 2 * 5e3, loop
        pytest.skip("no run kept within two steps of its schedule: UML stalled (host too loaded)")
    # The driver's velocity loop is the paper's controller: the robot lifts
    # off where the simulation does, within four communication steps (one
    # for reporting at the step's end, one for the held set-point, and two
    # for the steps that start late here, up to two steps each).
    assert abs(s["liftoff_time"] - simulated_liftoff(tmp_path)) < 4 * 0.005


def test_a_silent_emulator_ends_the_run_in_idle_within_the_timeout(emulator, tmp_path):
    emulator("--silent-after", "1.0")
    r, log, _, _ = hil_run(tmp_path, *PACE_OWN_MISSED, "--reply-timeout", "0.02", "--max-missed", "3")
    assert r.returncode == 1 and "no reply" in r.stderr, r.stderr
    msgs = list(can.CanutilsLogReader(str(log)))
    replies = [m for m in msgs if not m.is_remote_frame and (m.arbitration_id & 0xFFF) in (58, 59, 36, 21)]
    idle = [m for m in msgs if m.is_remote_frame and (m.arbitration_id & 0xFFF) == 43]
    assert idle, "the host must command IDLE"
    gap = idle[-1].timestamp - replies[-1].timestamp
    # Three unanswered reads of 20 ms each, every wait rounded up to the
    # UML kernel's timer tick (up to 10 ms; gaps of 60 to 90 ms are seen),
    # plus the step in which the silence began.
    assert gap < 3 * (0.02 + 0.01) + 0.03, f"IDLE {gap:.3f} s after the last reply"
    print(f"silent driver: IDLE {gap * 1e3:.1f} ms after its last reply")


def test_a_silent_host_is_dropped_to_idle_by_the_watchdog(emulator):
    from tinymovr import destroy_router, init_router
    from tinymovr.config import create_device
    import time

    emu = emulator()
    init_router(can.Bus, {"interface": "socketcan", "channel": "vcan0"})
    try:
        tm = create_device(node_id=1)
        tm.watchdog.timeout = 0.1
        tm.watchdog.enabled = True
        tm.controller.velocity_mode()
        assert int(tm.controller.state) == 2
        time.sleep(0.3)  # the host says nothing
        assert int(tm.controller.state) == 0
        assert int(tm.errors) == 0 and int(tm.controller.errors) == 0  # a trip is no error
    finally:
        destroy_router()
    assert "watchdog trips 1" in emu.stop()


def test_an_unknown_protocol_hash_is_refused(emulator, tmp_path):
    emulator("--hash", str(0x12345678))
    r, log, _, _ = hil_run(tmp_path)
    assert r.returncode == 1 and "protocol hash 305419896" in r.stderr, r.stderr
    assert "sent to IDLE" not in r.stderr and "not even IDLE" in r.stderr, r.stderr
    # Nothing but the hash read was sent.
    sent = [m for m in can.CanutilsLogReader(str(log)) if m.is_remote_frame or (m.arbitration_id & 0xFFF) != 0]
    assert [m.arbitration_id for m in sent if m.is_remote_frame] == [0x200000]


def test_an_error_bit_set_by_the_driver_stops_the_run(emulator, tmp_path):
    emulator("--error-after", "1.0")
    r, _, _, _ = hil_run(tmp_path, *PACE)
    # In the run: IDLE. On a loaded host UML may take longer than 1 s to
    # connect: then the error is latched at connect, where nothing but
    # reads has been sent, and the host says so (it sends nothing more).
    assert r.returncode == 1 and "errors UNDERVOLTAGE" in r.stderr, r.stderr
    assert "sent to IDLE" in r.stderr or "nothing but reads was sent" in r.stderr, r.stderr


def test_the_fmu_with_the_driver_in_the_loop(emulator, tmp_path):
    from fmpy import simulate_fmu

    fmu = str(ROOT / "target" / "fmu" / "WheelPendulum.fmu")
    emu = emulator("--tick", "0.001")
    # A 2 s watchdog: the FMU's lateness bound is half of it, above UML's
    # stalls on a loaded host (this test is about the interface, not pace).
    r = simulate_fmu(
        fmu, start_values={"reference": 1, "hil": 1, "hil_interface": "vcan0", "hil_watchdog": 2.0},
        output_interval=5e-3, stop_time=0.5, output=["psi_dot", "psi_dot_target", "I_q", "x", "measured"],
    )
    # The motor outputs are the driver's: measured, and following the
    # reference ramp -2t. A P loop lags it a little; in UML on a loaded
    # host the emulator's model clock can also lag the wall clock by tens
    # of ms, so only the tracking itself is asserted (within 30 %).
    assert all(r["measured"] == 1)
    assert abs(r["psi_dot"][-1] - r["psi_dot_target"][-1]) < 0.3 * abs(r["psi_dot_target"][-1]), (r["psi_dot"][-1], r["psi_dot_target"][-1])
    assert r["x"][-1] != 0.0  # the bodies move with the measured motion
    # fmi2Terminate / fmi2FreeInstance sent the driver to IDLE.
    assert "state 0" in emu.stop()


def test_the_fmu_reports_a_silent_driver_as_an_error(emulator):
    from fmpy import simulate_fmu

    fmu = str(ROOT / "target" / "fmu" / "WheelPendulum.fmu")
    emulator("--tick", "0.001", "--silent-after", "1.0")
    with pytest.raises(Exception, match="no reply|fmi2Error|status"):
        simulate_fmu(fmu, start_values={"reference": 1, "hil": 1, "hil_interface": "vcan0", "hil_watchdog": 2.0},
                     output_interval=5e-3, stop_time=3.0)


def test_the_bridge_serves_the_fmu_with_the_driver_in_the_loop(emulator, tmp_path):
    import signal
    import time

    import zenoh

    sys_path = str(ROOT / "examples")
    import sys

    sys.path.insert(0, sys_path)
    from zenoh_step import RemoteFmu, client_config

    emu = emulator("--tick", "0.001")
    p = subprocess.Popen(
        [str(ROOT / "target" / "release" / "wheelbot"), "bridge", "--fmu", str(ROOT / "target" / "fmu" / "WheelPendulum.fmu"),
         "--hil", "vcan0", "--can-log", str(tmp_path / "bridge.log"), "--set", "hil_watchdog=2.0", "--set", "reference=1", "--listen", "tcp/127.0.0.1:7449"],
        stderr=subprocess.PIPE, text=True,
    )
    try:
        s = zenoh.open(client_config("tcp/127.0.0.1:7449"))
        deadline = time.time() + 30
        while True:
            try:
                fmu = RemoteFmu(s, "wheelbot/wheel", timeout=2.0)
                break
            except Exception:
                assert time.time() < deadline and p.poll() is None
                time.sleep(0.2)
        # 50 Hz: each step is a Zenoh round trip, which in UML takes
        # several ms (the HIL plant stops a loop that falls behind by more
        # than half the watchdog).
        try:
            for _ in range(25):
                r = fmu.step(0.02)
        except RuntimeError:
            p.send_signal(signal.SIGINT)
            raise AssertionError(p.communicate(timeout=10)[1])
        assert r["outputs"]["measured"] == 1
        assert abs(r["time"] - 0.5) < 1e-9
        s.close()
    finally:
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=10) == 0
    assert "state 0" in emu.stop()
    # The bridge's frames, readable by python-can: a set-point per step.
    msgs = list(can.CanutilsLogReader(str(tmp_path / "bridge.log")))
    assert sum(1 for m in msgs if not m.is_remote_frame and (m.arbitration_id & 0xFFF) == 27) >= 25
