"""Run inside User-Mode Linux with vcan0 up (scripts/uml-vcan.sh), started
by tests/python/test_hil_vcan.py. Fixtures: the emulator as a process."""

import json
import pathlib
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release"

# For runs that test something else than keeping pace: a rate that UML's
# one slow CPU keeps, and a watchdog, a lateness bound and a count of
# missed replies above its stalls (UML is one host process; on a loaded
# host it stalls for a few hundred ms at times, and a slow one kept its
# loop 16 ms late for a second in CI: with the default 3 x 20 ms the host
# gave up on a driver that was only starved of CPU, as the driver of a
# test with a 40 ms late reply was).
# (The reply timeout stays the default 20 ms.) PACE_OWN_MISSED is for a
# test that sets its own count (an option may be given once).
PACE_OWN_MISSED = ("--step", "0.005", "--watchdog", "2.0", "--max-lateness", "1.5")
PACE = PACE_OWN_MISSED + ("--max-missed", "20")


class Emu:
    def __init__(self, tmp, *args):
        self.log = tmp / "emu.log"
        self.p = subprocess.Popen(
            [str(BIN / "tinymovr-emu"), "--interface", "vcan0", "--can-log", str(self.log), *args],
            stderr=subprocess.PIPE, text=True,
        )
        time.sleep(0.5)  # up and ticking (UML starts a process slowly)
        assert self.p.poll() is None, self.p.stderr.read()

    def stop(self):
        self.p.send_signal(2)
        self.p.wait(timeout=10)
        return self.p.stderr.read()


@pytest.fixture
def emulator(tmp_path):
    started = []

    def start(*args):
        e = Emu(tmp_path, *args)
        started.append(e)
        return e

    yield start
    for e in started:
        if e.p.poll() is None:
            e.stop()


def hil_run(tmp_path, *args, timeout=60):
    log, csv = tmp_path / "host.log", tmp_path / "run.csv"
    t0 = time.monotonic()
    r = subprocess.run(
        [str(BIN / "hil-run"), "--interface", "vcan0", "--can-log", str(log), "--csv", str(csv), *args],
        capture_output=True, text=True, timeout=timeout,
    )
    return r, log, csv, time.monotonic() - t0


def hil_popen(tmp_path, *args):
    """hil-run as a process (for the signal tests)."""
    log, csv = tmp_path / "host.log", tmp_path / "run.csv"
    p = subprocess.Popen(
        [str(BIN / "hil-run"), "--interface", "vcan0", "--can-log", str(log), "--csv", str(csv), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    return p, log


def idle_events(emu_stderr):
    """The emulator's ends of closed loop: [(cause, unix time)], and the
    fault time and idle events on its own clock."""
    import re

    unix = re.search(r"idle events unix \[([^\]]*)\]", emu_stderr)
    events = []
    if unix and unix.group(1).strip():
        for e in unix.group(1).split():
            cause, t = e.split("@")
            events.append((cause, float(t)))
    own = re.search(r"idle events \[([^\]]*)\], fault at (none|[0-9.]+ s)", emu_stderr)
    assert own, emu_stderr
    clock = [(c, float(t)) for c, t in re.findall(r"(\w+) at ([0-9.]+) s", own.group(1))]
    fault = None if own.group(2) == "none" else float(own.group(2).split()[0])
    return events, clock, fault


def fault_row(fault, host, to_idle_s):
    """A row of the fault table, collected from the output."""
    t = "n/a" if to_idle_s is None else f"{to_idle_s * 1e3:.1f} ms"
    print(f"FAULT-TABLE | {fault} | {host} | {t}")


def run_keeping_pace(start_emulator, tmp_path, *args, tries=6):
    """hil-run for a result compared with a simulation: a run that the host
    stopped for falling behind (UML stalled on a loaded host; the message
    says so) is not a result, and is run again, up to `tries` times, each
    on a fresh emulator (the robot of the last one is no longer at rest).
    Returns the run and its emulator's end report."""
    for _ in range(tries):
        emu = start_emulator()
        r, _, _, _ = hil_run(tmp_path, *args)
        report = emu.stop()
        if r.returncode == 0 or "fell behind" not in r.stderr:
            return r, report
        print("hil-run fell behind (UML stalled); once more:", r.stderr.splitlines()[-1])
    # The host said, every time, that it could not keep pace: on a host this
    # loaded, UML gives no result to compare (on a quiet one the first run
    # keeps pace).
    pytest.skip(f"UML could not keep pace in {tries} runs (host too loaded): {r.stderr.splitlines()[-1]}")


def run_clean(start_emulator, tmp_path, step, *args, tries=8):
    """hil-run until a run keeps within two steps of its schedule (UML's
    timer tick is 10 ms): the body model takes each measured change of
    psi' to have happened within its step, so a later step shows it an
    acceleration that did not happen, and such a run cannot be compared
    with a simulation (seen here: a lift-off at 5.09 s after a 15 ms
    stall). Returns the last completed run, its emulator's report, and
    whether it was clean."""
    r = report = None
    for _ in range(tries):
        r, report = run_keeping_pace(start_emulator, tmp_path, "--step", str(step), *args)
        if r.returncode != 0:
            return r, report, False
        loop = json.loads(r.stdout)["loop"]
        # Both: a step that woke late, and a set-point that went out late
        # (in torque mode the driver then held the previous torque longer
        # than the body model assumes; a clean-looking run once lifted
        # off 0.13 s early this way).
        late = max(loop["lateness"]["max_us"], loop["setpoint_lateness"]["max_us"]) * 1e-6
        if late <= 2 * step:
            return r, report, True
        print(f"hil-run fell {late * 1e3:.1f} ms behind at worst (UML stalled); once more")
    return r, report, False
