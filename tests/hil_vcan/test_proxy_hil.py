"""The proxy FMU in front of a bridge in HIL mode, on vcan0 inside UML:
fmpy steps the vertical jump on the tool's side of the Zenoh link, the
bridge drives the (emulated) motor driver on the robot's side. Needs the
workspace built (scripts/test.sh: `cargo build --release --workspace
--all-targets`); there is no cargo in here."""

import json
import signal
import socket
import subprocess
import time

import pytest
from conftest import BIN, ROOT


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def needed(*names):
    for n in names:
        if not (BIN / n).exists():
            pytest.fail(f"{BIN / n} is missing: run `cargo build --release --workspace --all-targets` first")


# What the driver-in-the-loop plant says when UML, not the code, failed:
# the host starved of CPU (its loop behind the wall clock, or the driver's
# replies missed 3 times in a row at 20 ms: the FMU's defaults).
STALLED = ("fell behind the wall clock", "missed in a row")


class Stalled(Exception):
    pass


def proxy_run(emulator, tmp_path, h):
    """One run: a fresh emulator (the last one's robot is not at rest), a
    bridge in HIL mode, the proxy FMU made against it, fmpy steps it.
    Returns fmpy's result, the wall time, the bridge's stderr and the
    emulator's report; raises Stalled when the plant stopped for a stall."""
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    emu = emulator("--tick", "0.001")
    port = free_port()
    bridge = subprocess.Popen(
        [str(BIN / "wheelbot"), "bridge", "--fmu", str(ROOT / "target" / "fmu" / "WheelPendulum.fmu"),
         # The paper's contact model: the run ends at the landing.
         "--hil", "vcan0", "--set", "hil_watchdog=0.5", "--set", "contact_model=0", "--key", "wheelbot/robot",
         "--listen", f"tcp/127.0.0.1:{port}"],
        stderr=subprocess.PIPE, text=True,
    )
    failed = None
    try:
        proxy = tmp_path / "Robot.fmu"
        deadline = time.time() + 60
        while True:
            r = subprocess.run(
                [str(BIN / "wheelbot"), "proxy-fmu", "--key", "wheelbot/robot", "--connect", f"tcp/127.0.0.1:{port}",
                 "--out", str(proxy), "--connect-timeout", "5"],
                capture_output=True, text=True,
            )
            if r.returncode == 0:
                break
            assert time.time() < deadline and bridge.poll() is None, r.stderr
            time.sleep(0.5)
        t0 = time.monotonic()
        try:
            res = simulate_fmu(str(proxy), start_values={"reference": 1}, output_interval=h, stop_time=6.0,
                               output=["time", "psi_dot", "measured", "liftoff_time", "landing_time", "x"])
        except FMICallException as e:
            failed = e
        wall = time.monotonic() - t0
    finally:
        bridge.send_signal(signal.SIGINT)
        err = bridge.communicate(timeout=30)[1]
    report = emu.stop()
    if failed is not None:
        # The cause from the bridge's log, which has the FMU's messages.
        # (Not through fmpy's `logger` argument: with it, a later FMU in
        # the same process that logged an error crashed in fmi2DoStep, a
        # segmentation fault two tests later, and not without it: fmpy's
        # native logging proxy seems to keep the last such logger for the
        # process, called after the Python callback was freed.)
        why = f"{failed}; bridge: " + err[-1500:]
        if any(k in why for k in STALLED):
            raise Stalled(why)
        raise AssertionError(f"{failed}: {why}")
    assert bridge.returncode == 0, err
    return res, wall, err, report


def test_fmpy_runs_the_jump_through_the_proxy_with_the_driver_in_the_loop(emulator, tmp_path):
    needed("wheelbot", "wheelbot-bridge", "libwheelbot_proxy.so", "tinymovr-emu")
    h = 0.02  # see below
    # A run the plant stopped because UML stalled (it says so, with the
    # driver sent to IDLE, as it must) is run again, up to three times in
    # all; any other failure fails at once.
    for attempt in range(3):
        try:
            res, wall, err, report = proxy_run(emulator, tmp_path, h)
            break
        except Stalled as e:
            print(f"the HIL plant stopped for a stall (attempt {attempt + 1}): {e}")
            if attempt == 2:
                raise AssertionError(f"every attempt stalled; last: {e}") from None
    assert "terminated and freed" in err, err
    # The motor outputs were the driver's, for the whole run.
    assert all(res["measured"] == 1)
    # The run ended at a landing (fmi2Discard, terminated) after a jump
    # where the simulation jumps: within four communication steps, as in
    # the 200 Hz HIL test without the proxy (test_vcan.py says why). At
    # 50 Hz here: inside UML every step also carries a Zenoh round trip
    # through ptrace'd system calls on one slow virtual CPU; at 200 Hz this
    # loop fell to half the wall-clock pace (seen: 11.4 s for 5.5 s) and the
    # driver's motion drifted from the model's clock (lift-off 43 ms early,
    # 47 ms late, or none); at 100 Hz it kept pace on a quiet host (lift-off
    # 12 ms late) but fell behind by more than the 0.25 s bound on a busy
    # one (CI; a clean clone here), and every retry did too. At 50 Hz: 32
    # ms late, with a second UML busy beside it.
    sim = json.loads(subprocess.run(
        [str(BIN / "wheelbot"), "simulate", "--reference", "vertical-jump", "--set", "contact_model=0",
         "--out", str(tmp_path / "sim.csv"), "--summary-json", "-"], check=True, capture_output=True, text=True).stdout)
    liftoff, landing = res["liftoff_time"][-1], res["landing_time"][-1]
    print(f"HIL through the proxy: lift-off {liftoff:.4f} s (simulated {sim['liftoff_time']:.4f} s), "
          f"landing {landing:.4f} s, {len(res)} samples, {wall:.2f} s of wall clock")
    assert res["time"][-1] < 6.0 and landing > liftoff > 0
    assert abs(liftoff - sim["liftoff_time"]) < 4 * h
    # fmi2Terminate went through the proxy and the bridge: the driver idles.
    assert "state 0" in report
