"""The host that cannot lie, on real SocketCAN (vcan0 in UML): each fault
injected in tinymovr-emu, and hil-run killed by SIGINT, SIGTERM and
SIGKILL, ends with the driver in IDLE (or untouched, for a firmware we do
not know) and a message naming the cause. Each test prints its row of the
fault table (`FAULT-TABLE | fault | what the host said | time to IDLE`),
the time measured on the emulator's clock from the fault (or from the
signal) to its leaving closed loop."""

import json
import re
import signal
import struct
import subprocess
import time

import can
import pytest
from conftest import PACE, ROOT, fault_row, hil_popen, hil_run, idle_events, run_clean

STEP = 0.005
# The SIGKILL test's watchdog, above UML's stalls (a trip before the kill
# would end the run by itself). UML is one host process: on a loaded host
# it stalls now and then, for up to a few hundred ms.
WATCHDOG = 1.0
STALL = 0.3
# UML's timer tick: a wait there ends up to 10 ms late.
TICK = 0.01


def last_line(stderr):
    return [line for line in stderr.splitlines() if line.startswith("hil-run:")][-1]


def host_stalled(stderr):
    """The host's loop report says it missed deadlines or fell behind."""
    m = re.search(r"(\d+) missed deadlines", stderr)
    return "fell behind" in stderr or (m is not None and int(m.group(1)) > 0)


def idle_after_fault(emu_err):
    _, clock, fault = idle_events(emu_err)
    later = [t for _, t in clock if fault is not None and t >= fault]
    return (later[0] - fault) if later else None, clock


def run_fault(emulator, tmp_path, emu_args, expect, name):
    emu = emulator("--tick", "0.001", *emu_args)
    r, log, _, _ = hil_run(tmp_path, *PACE)
    err = emu.stop()
    assert r.returncode == 1, (r.returncode, r.stderr)
    msg = last_line(r.stderr)
    for e in expect:
        assert e in msg, msg
    # The loop figures are printed at the end of every run.
    assert "lateness p50" in r.stderr, r.stderr
    assert "state 0" in err, err
    to_idle, clock = idle_after_fault(err)
    assert clock, err
    fault_row(name, msg, to_idle)
    return r, msg, err, to_idle


def test_a_late_reply_is_matched_and_its_duplicate_dropped(emulator, tmp_path):
    # One 40 ms stall: the host (20 ms reply timeout) asks again; the
    # duplicate must be dropped, the run goes on to the landing.
    # A failed run in which the host itself missed deadlines (UML starved
    # of CPU: both ends stalled) is no result: again, with a fresh emulator
    # (its late reply is spent). A host that mishandles the duplicate fails
    # every time, stalled or not.
    for _ in range(4):
        emu = emulator("--tick", "0.001", "--late-after", "1.0", "--late-by", "0.04")
        r, _, _, _ = hil_run(tmp_path, *PACE)
        err = emu.stop()
        if r.returncode == 0 or not host_stalled(r.stderr):
            break
        print("hil-run stalled (UML starved); once more:", last_line(r.stderr))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["error"] is None and s["stale_replies"] >= 1, s
    assert "fault at none" not in err, err
    fault_row("answers late once (40 ms stall)", f"re-requested; {s['stale_replies']} stale replies dropped; run completed", None)


def test_a_nan_velocity_is_a_fault(emulator, tmp_path):
    _, _, _, to_idle = run_fault(
        emulator, tmp_path, ["--bad-velocity-after", "1.0"],
        ["velocity_estimate` reads NaN", "not a finite number", "the driver was sent to IDLE"], "velocity estimate NaN")
    # Found in the step it came in: one step, the reply timeout and a tick.
    assert to_idle is not None and to_idle < STEP + 0.02 + TICK


def test_an_absurd_velocity_is_a_fault(emulator, tmp_path):
    run_fault(emulator, tmp_path, ["--bad-velocity-after", "1.0", "--bad-velocity", "1e12"],
              ["more than twice the velocity limit", "sent to IDLE"], "velocity estimate 1e12 ticks/s")


def test_a_short_reply_is_a_fault(emulator, tmp_path):
    run_fault(emulator, tmp_path, ["--short-reply-after", "1.0"],
              # The first short reply may be of any endpoint the round reads
              # (an F32 estimate, 4 bytes, or the U8 state, 1 byte).
              ["malformed reply", "takes", "got", "sent to IDLE"], "a reply one byte short")


def test_a_sensor_error_is_named(emulator, tmp_path):
    _, msg, _, _ = run_fault(emulator, tmp_path, ["--sensor-error-after", "1.0"],
                             ["sensors.setup.onboard.errors READING_UNSTABLE", "sent to IDLE"],
                             "sensor error (onboard READING_UNSTABLE)")
    assert "watchdog" not in msg and "lost link" not in msg, msg


@pytest.mark.parametrize("setting", ["watchdog.timeout", "controller.velocity.limit", "controller.current.Iq_limit"])
def test_an_ignored_setting_is_refused_before_closed_loop(emulator, tmp_path, setting):
    emu = emulator("--ignore-write", setting)
    r, _, _, _ = hil_run(tmp_path, *PACE)
    err = emu.stop()
    assert r.returncode == 1, r.stderr
    msg = last_line(r.stderr)
    assert f"did not take `{setting}`" in msg and "sent to IDLE" in msg, msg
    events, _, _ = idle_events(err)
    assert events == [] and "state 0" in err, err  # closed loop was never entered
    fault_row(f"ignores `{setting}`", msg, 0.0)


def test_an_unanswered_hash_read_gets_nothing_else(emulator, tmp_path):
    emulator("--silent-after", "0")
    r, log, _, _ = hil_run(tmp_path, *PACE)
    assert r.returncode == 1, r.stderr
    msg = last_line(r.stderr)
    assert "no reply to `protocol_hash`" in msg and "not even IDLE" in msg and "sent to IDLE" not in msg, msg
    sent = list(can.CanutilsLogReader(str(log)))
    assert sent and all(m.is_remote_frame and m.arbitration_id == 0x200000 for m in sent), sent
    fault_row("no reply to the hash read", msg, None)


def test_an_unknown_firmware_is_left_untouched(emulator, tmp_path):
    emu = emulator("--hash", "1234")
    r, log, _, _ = hil_run(tmp_path, *PACE)
    err = emu.stop()
    assert r.returncode == 1, r.stderr
    msg = last_line(r.stderr)
    assert "protocol hash 1234" in msg and "not even IDLE" in msg, msg
    sent = [m for m in can.CanutilsLogReader(str(log)) if m.is_remote_frame or (m.arbitration_id & 0xFFF) != 0]
    assert [m.arbitration_id for m in sent if m.is_remote_frame] == [0x200000]
    # Untouched: its power-up watchdog timeout (1 s), never in closed loop.
    assert "watchdog timeout 1 s" in err and "idle events []" in err, err
    fault_row("unknown firmware (hash 1234)", msg, None)


def signal_test(emulator, tmp_path, sig, code, name):
    emu = emulator("--tick", "0.001")
    p, log = hil_popen(tmp_path, *PACE)
    time.sleep(2.0)  # well into the run (connect, then the ramp)
    assert p.poll() is None, p.communicate()
    sent_at = time.time()
    p.send_signal(sig)
    out, err_host = p.communicate(timeout=20)
    err = emu.stop()
    assert p.returncode == code, (p.returncode, err_host)
    msg = last_line(err_host)
    assert f"interrupted by {name}" in msg and "the driver was sent to IDLE" in msg, msg
    assert "lateness p50" in err_host  # the loop figures
    assert json.loads(out)["error"].startswith(f"interrupted by {name}")
    # The log was flushed: it ends with the IDLE command.
    msgs = list(can.CanutilsLogReader(str(log)))
    assert msgs[-1].is_remote_frame and (msgs[-1].arbitration_id & 0xFFF) == 43, msgs[-1]
    events, _, _ = idle_events(err)
    assert events and events[-1][0] == "Host", err
    to_idle = events[-1][1] - sent_at
    # Seen at the end of the step under way (a step and its reads, each
    # wait up to a UML timer tick late), then IDLE at once.
    assert -TICK < to_idle < STEP + 3 * (0.02 + TICK), to_idle
    fault_row(f"hil-run gets {name}", msg, to_idle)


def test_sigint_sends_idle_flushes_the_log_and_exits_130(emulator, tmp_path):
    signal_test(emulator, tmp_path, signal.SIGINT, 130, "SIGINT")


def test_sigterm_sends_idle_flushes_the_log_and_exits_143(emulator, tmp_path):
    signal_test(emulator, tmp_path, signal.SIGTERM, 143, "SIGTERM")


def test_a_signal_ends_the_wait_for_a_silent_driver_at_once(emulator, tmp_path):
    # The red team's (issue 10): a driver silent from 3 s on and a host
    # that would wait 50 s for it (0.5 s timeouts, 100 in a row; the
    # watchdog above that). SIGTERM used to wait for the whole 50 s; the
    # wait on the socket now looks at the stop request every 5 ms.
    # (Silent from 3 s: hil-run takes up to a second or two to connect in
    # UML on a loaded host.)
    emu = emulator("--tick", "0.001", "--silent-after", "3.0")
    p, log = hil_popen(tmp_path, "--step", "0.01", "--watchdog", "60", "--reply-timeout", "0.5",
                       "--max-missed", "100", "--max-lateness", "0.9")
    time.sleep(6.0)
    assert p.poll() is None, p.communicate()
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    out, err_host = p.communicate(timeout=60)
    took = time.monotonic() - t0
    emu.stop()
    assert p.returncode == 143, (p.returncode, err_host)
    msg = last_line(err_host)
    assert "interrupted by SIGTERM" in msg and "the driver was sent to IDLE" in msg, msg
    assert json.loads(out)["error"].startswith("interrupted by SIGTERM")
    msgs = list(can.CanutilsLogReader(str(log)))
    assert msgs[-1].is_remote_frame and (msgs[-1].arbitration_id & 0xFFF) == 43, msgs[-1]
    assert took < 0.2 + STALL, took
    fault_row("SIGTERM while the host waits for a silent driver (0.5 s x 100)", msg, took)


def test_sigkill_is_caught_by_the_driver_s_watchdog(emulator, tmp_path):
    emu = emulator("--tick", "0.001")
    p, _ = hil_popen(tmp_path, "--step", str(STEP), "--watchdog", str(WATCHDOG), "--max-lateness", "0.9")
    time.sleep(2.0)
    assert p.poll() is None, p.communicate()
    killed_at = time.time()
    p.kill()
    p.communicate(timeout=20)
    time.sleep(WATCHDOG + STALL + 0.5)  # the driver's watchdog, on its clock
    err = emu.stop()
    assert p.returncode == -signal.SIGKILL
    events, _, _ = idle_events(err)
    assert events and events[-1][0] == "Watchdog" and "watchdog trips 1" in err, err
    to_idle = events[-1][1] - killed_at
    # The watchdog counts from the last frame, sent at most a step (and its
    # reads) before the kill; the emulator checks it each tick (1 ms), late
    # by up to a UML timer tick, or a stall.
    assert WATCHDOG - 1 / 122.07 - STEP - 0.02 - TICK < to_idle < WATCHDOG + 0.001 + TICK + STALL, to_idle
    fault_row("hil-run gets SIGKILL", "(nothing: killed) the driver's watchdog", to_idle)


def discrete_law_liftoff(step):
    """The same controller as hil-run's torque mode, simulated: the FMU in
    torque mode (`control_mode = 0`), `tau_cmd = k_p (psi_dot_ref - psi_dot)`
    computed from its output at the start of each step and held over it.
    The lift-off time as hil-run reports it (the end of the step in which
    it happened)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmu = str(ROOT / "target" / "fmu" / "WheelPendulum.fmu")
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="law")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setInteger([vr["control_mode"]], [0])
    s.enterInitializationMode()
    s.exitInitializationMode()
    k_p = s.getReal([vr["k_p"]])[0]
    try:
        for i in range(round(6.0 / step)):
            t = i * step
            # The paper's vertical jump (docs/src/model.md): -2t until 5 s, -40 until
            # 5.2 s, then 200 rad/s.
            ref = -2.0 * t if t < 5.0 else (-40.0 if t < 5.2 else 200.0)
            psi_dot = s.getReal([vr["psi_dot"]])[0]
            s.setReal([vr["tau_cmd"]], [k_p * (ref - psi_dot)])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            if s.getInteger([vr["jumps"]])[0] > 0:
                return (i + 1) * step
    finally:
        s.terminate()
        s.freeInstance()
    raise AssertionError("the simulated discrete law does not lift off")


def test_torque_mode_end_to_end(emulator, tmp_path):
    # The driver in current mode on real SocketCAN: every step writes the
    # Iq set-point (ep 33), the velocity set-point (ep 27) is only zeroed
    # at connect; the run ends with IDLE. Compared with the same
    # discrete law simulated only for a run that kept within two steps of
    # its schedule (see run_clean).
    r, report, clean = run_clean(lambda: emulator("--tick", "0.001"), tmp_path, STEP,
                                 "--realtime", "--control", "torque", "--watchdog", "0.5", "--max-lateness", "0.015")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["control"] == "torque" and s["error"] is None, s
    assert "state 0" in report
    msgs = list(can.CanutilsLogReader(str(tmp_path / "host.log")))
    iq_writes = [m for m in msgs if not m.is_remote_frame and (m.arbitration_id & 0xFFF) == 33]
    vel_writes = [m for m in msgs if not m.is_remote_frame and (m.arbitration_id & 0xFFF) == 27]
    assert len(iq_writes) >= s["steps"], (len(iq_writes), s["steps"])
    assert vel_writes and all(struct.unpack("<f", bytes(m.data))[0] == 0.0 for m in vel_writes), vel_writes
    # Within the current limit read back (tau_max / K_t = 14.96 A).
    iq = [struct.unpack("<f", bytes(m.data))[0] for m in iq_writes]
    assert max(abs(x) for x in iq) <= 14.97, max(abs(x) for x in iq)
    sim = discrete_law_liftoff(STEP)
    print(f"torque mode at 200 Hz in UML: lift-off {s['liftoff_time']}, the same law simulated {sim}; "
          f"lateness max {s['loop']['lateness']['max_us'] / 1e3:.1f} ms")
    if not clean:
        pytest.skip("no run kept within two steps of its schedule: UML stalled (host too loaded)")
    if s["liftoff_time"] is not None and s["liftoff_time"] < 5.2:
        # Known, open: in the full contact model the HIL bodies slip through
        # the pre-swing, and their normal force follows the torque inferred
        # from the measured psi'' of each 5 ms step; UML's 10 ms timer makes
        # that psi'' spiky enough for a lift-off before the jump (seen at
        # 5.095 and 5.155 s, against 5.29 simulated and 5.295 with the
        # in-process emulator at the same rate). The derived comparison is
        # the in-memory one at 1 kHz (hil/tests/torque_mode.rs).
        pytest.xfail(f"HIL lift-off {s['liftoff_time']} s in the pre-swing (UML timing, full contact model)")
    # The same discrete law: the HIL run differs by the emulator's 1 ms
    # tick (a torque takes effect up to a tick late) and by late steps (two
    # at most): lift-off within two steps and a tick.
    assert abs(s["liftoff_time"] - sim) <= 2 * STEP + 0.001 + 1e-9, (s["liftoff_time"], sim)


def test_realtime_is_granted_or_refused_with_a_message(emulator, tmp_path):
    emulator("--tick", "0.001")
    r, _, _, _ = hil_run(tmp_path, "--realtime", "--t-end", "0.5", *PACE)
    assert r.returncode == 0, r.stderr
    assert "SCHED_FIFO" in r.stderr, r.stderr
    s = json.loads(r.stdout)
    assert "SCHED_FIFO" in s["realtime"]
    print("real time in UML:", s["realtime"], json.dumps(s["loop"]))


def test_sighup_sends_idle_flushes_the_log_and_exits_129(emulator, tmp_path):
    # A closed terminal (an ssh session that drops) stops the run as well.
    signal_test(emulator, tmp_path, signal.SIGHUP, 129, "SIGHUP")
