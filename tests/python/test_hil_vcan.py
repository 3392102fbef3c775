"""The SocketCAN tests of tests/hil_vcan, inside User-Mode Linux (this
machine's kernel has no CAN; scripts/uml-vcan.sh boots one that has, with
vcan0, and the host's files through hostfs)."""

import re
import subprocess
import sys

from conftest import ROOT


def test_socketcan_tests_pass_inside_user_mode_linux():
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "wheelbot-hil", "--bins"], cwd=ROOT, check=True)
    subprocess.run(["cargo", "build", "--release", "-q", "--bin", "wheelbot"], cwd=ROOT, check=True)
    r = subprocess.run(
        [str(ROOT / "scripts" / "uml-vcan.sh"), "--timeout", "600", "--",
         sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider", "tests/hil_vcan"],
        cwd=ROOT, capture_output=True, text=True, timeout=700,
    )
    print(r.stdout)
    print(r.stderr, file=sys.stderr)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    # (An expected failure is reported as "xfailed": not a failure.)
    assert " passed" in r.stdout and not re.search(r"\b\d+ failed\b", r.stdout)
