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


def test_fmpy_runs_the_jump_through_the_proxy_with_the_driver_in_the_loop(emulator, tmp_path):
    from fmpy import simulate_fmu

    needed("wheelbot", "wheelbot-bridge", "libwheelbot_proxy.so", "tinymovr-emu")
    emu = emulator("--tick", "0.001")
    port = free_port()
    bridge = subprocess.Popen(
        [str(BIN / "wheelbot"), "bridge", "--fmu", str(ROOT / "target" / "fmu" / "WheelPendulum.fmu"),
         # The paper's contact model: the run ends at the landing.
         "--hil", "vcan0", "--set", "hil_watchdog=0.5", "--set", "contact_model=0", "--key", "wheelbot/robot",
         "--listen", f"tcp/127.0.0.1:{port}"],
        stderr=subprocess.PIPE, text=True,
    )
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
        h = 0.01  # see below
        t0 = time.monotonic()
        res = simulate_fmu(str(proxy), start_values={"reference": 1}, output_interval=h, stop_time=6.0,
                           output=["time", "psi_dot", "measured", "liftoff_time", "landing_time", "x"])
        wall = time.monotonic() - t0
    finally:
        bridge.send_signal(signal.SIGINT)
        err = bridge.communicate(timeout=30)[1]
    assert bridge.returncode == 0, err
    # The motor outputs were the driver's, for the whole run.
    assert all(res["measured"] == 1)
    # The run ended at a landing (fmi2Discard, terminated) after a jump
    # where the simulation jumps: within four communication steps, as in
    # the 200 Hz HIL test without the proxy (test_vcan.py says why). At
    # 100 Hz here: inside UML every step also carries a Zenoh round trip
    # through ptrace'd system calls on one slow virtual CPU; at 200 Hz this
    # loop fell to half the wall-clock pace (seen: 11.4 s for 5.5 s) and the
    # driver's motion drifted from the model's clock (lift-off 43 ms early,
    # 47 ms late, or none).
    sim = json.loads(subprocess.run(
        [str(BIN / "wheelbot"), "simulate", "--reference", "vertical-jump", "--set", "contact_model=0",
         "--out", str(tmp_path / "sim.csv"), "--summary-json", "-"], check=True, capture_output=True, text=True).stdout)
    liftoff, landing = res["liftoff_time"][-1], res["landing_time"][-1]
    print(f"HIL through the proxy: lift-off {liftoff:.4f} s (simulated {sim['liftoff_time']:.4f} s), "
          f"landing {landing:.4f} s, {len(res)} samples, {wall:.2f} s of wall clock")
    assert res["time"][-1] < 6.0 and landing > liftoff > 0
    assert abs(liftoff - sim["liftoff_time"]) < 4 * h
    # fmi2Terminate went through the proxy and the bridge: the driver idles.
    assert "state 0" in emu.stop()
    assert "terminated and freed" in err
