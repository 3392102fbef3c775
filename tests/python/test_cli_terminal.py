"""The long commands show a progress bar on a terminal (a pseudo-terminal
here), and none with -q or on a pipe: `sweep` had none (issue 17),
`optimize` had one."""

import os
import pty
import select
import subprocess
import time

from conftest import ROOT

WHEELBOT = str(ROOT / "target" / "release" / "wheelbot")


def on_a_terminal(args, tmp_path):
    """Runs `wheelbot ARGS` with its standard error on a pseudo-terminal;
    returns what the terminal showed and the exit code."""
    master, slave = pty.openpty()
    p = subprocess.Popen([WHEELBOT, *args], cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=slave)
    os.close(slave)
    shown = b""
    deadline = time.time() + 300
    while time.time() < deadline:
        r, _, _ = select.select([master], [], [], 0.5)
        if r:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed its end
                break
            if not chunk:
                break
            shown += chunk
        elif p.poll() is not None:
            break
    p.wait(timeout=60)
    os.close(master)
    return shown.decode(errors="replace"), p.returncode


SWEEP = ["sweep", "--vary", "mu=0.2:1.0:12", "--vary", "e_n=0.2:0.8:10", "--t-end", "6", "--threads", "1",
         "--out", "s.csv"]


def test_sweep_shows_a_progress_bar_on_a_terminal(tmp_path):
    shown, code = on_a_terminal(SWEEP, tmp_path)
    assert code == 0, shown
    assert "/120" in shown and "run " in shown, f"a bar counting the 120 runs: {shown[-400:]!r}"
    assert (tmp_path / "s.csv").is_file()


def test_optimize_shows_a_progress_bar_on_a_terminal(tmp_path):
    shown, code = on_a_terminal(["optimize", "--generations", "3", "--population", "4", "--t-end", "6",
                                 "--out-dir", "best"], tmp_path)
    assert code == 0, shown
    assert "generation" in shown and "/3" in shown, shown[-400:]


def test_quiet_shows_no_bar_and_a_pipe_gets_none(tmp_path):
    shown, code = on_a_terminal(["-q", *SWEEP], tmp_path)
    assert code == 0 and shown.strip() == "", repr(shown)
    r = subprocess.run([WHEELBOT, *SWEEP], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0
    assert "/120" not in r.stderr and "\x1b[" not in r.stderr, r.stderr


def test_a_long_simulate_shows_a_spinner_and_a_short_one_draws_nothing(tmp_path):
    # 120 s of the driver's 20 kHz loop: a second or more of work.
    shown, code = on_a_terminal(["simulate", "--set", "control_mode=2", "--t-end", "120"], tmp_path)
    assert code == 0, shown
    assert "simulating to 120 s" in shown, shown[-400:]
    shown, code = on_a_terminal(["simulate", "--t-end", "1"], tmp_path)
    assert code == 0 and "simulating" not in shown, shown
