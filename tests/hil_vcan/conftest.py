"""Run inside User-Mode Linux with vcan0 up (scripts/uml-vcan.sh), started
by tests/python/test_hil_vcan.py. Fixtures: the emulator as a process."""

import pathlib
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release"


class Emu:
    def __init__(self, tmp, *args):
        self.log = tmp / "emu.log"
        self.p = subprocess.Popen(
            [str(BIN / "tinymovr-emu"), "--interface", "vcan0", "--can-log", str(self.log), *args],
            stderr=subprocess.PIPE, text=True,
        )
        time.sleep(0.2)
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
