"""The Zenoh bridge with the Python client (eclipse-zenoh): the same
trajectory as the FMU stepped directly with fmpy, bit for bit; bad
messages answered with errors while the bridge keeps serving."""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import zenoh
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import ROOT

sys.path.insert(0, str(ROOT / "examples"))
from zenoh_step import RemoteFmu, client_config, vertical_jump  # noqa: E402


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def bridge(fmu_path):
    # `wheelbot bridge` runs the wheelbot-bridge program next to it; the
    # selection of `cargo test --workspace` builds both (see test_proxy_fmu).
    subprocess.run(["cargo", "build", "--release", "-q", "--workspace", "--all-targets"], cwd=ROOT, check=True)
    port = free_port()
    prefix = "wheelbot/pytest"
    p = subprocess.Popen(
        [str(ROOT / "target" / "release" / "wheelbot"), "bridge", "--fmu", fmu_path, "--key", prefix,
         "--listen", f"tcp/127.0.0.1:{port}"],
        stderr=subprocess.PIPE, text=True,
    )
    session = zenoh.open(client_config(f"tcp/127.0.0.1:{port}"))
    deadline = time.time() + 20
    while True:
        try:
            fmu = RemoteFmu(session, prefix, timeout=2.0)
            break
        except Exception:
            if time.time() > deadline or p.poll() is not None:
                p.kill()
                pytest.fail("the bridge did not come up: " + (p.stderr.read() if p.poll() is not None else ""))
            time.sleep(0.1)
    yield fmu, p
    session.close()
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=10) == 0
    assert "terminated and freed" in p.stderr.read()


def direct_fmpy(fmu_path, h, t_end=8.0):
    md = read_model_description(fmu_path)
    d = extract(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v for v in md.modelVariables if v.causality == "output"]
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="direct")
    s.instantiate()
    s.setInteger([vr["reference"]], [1])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    t, rows = 0.0, []
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Discard
    for k in range(round(t_end / h)):
        try:
            s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
            done = False
        except FMICallException as e:
            assert e.status == fmi2Discard
            t = s.getRealStatus(2)  # fmi2LastSuccessfulTime
            done = True
        row = {"time": t}
        for v in outs:
            row[v.name] = s.getReal([v.valueReference])[0] if v.type == "Real" else s.getInteger([v.valueReference])[0]
        rows.append(row)
        if done:
            break
    s.terminate()
    s.freeInstance()
    return rows


def test_python_client_steps_the_vertical_jump_bit_for_bit(bridge, fmu_path):
    fmu, _ = bridge
    h = 1e-3
    remote = vertical_jump(fmu, h)
    direct = direct_fmpy(fmu_path, h)
    # The default contact model: slips, impacts and flights to 8 s.
    assert len(remote) == len(direct) == 8000
    for r, d in zip(remote, direct):
        assert r["time"] == d["time"]
        for name, value in r["outputs"].items():
            assert value == d[name], (r["time"], name)
    assert remote[-1]["outputs"]["landings"] >= 2
    assert not remote[-1]["terminated"] and remote[-1]["status"] == "ok"


def test_bad_messages_get_error_replies_and_the_bridge_keeps_serving(bridge):
    fmu, p = bridge
    fmu.call("reset")
    for key, payload, needle in [
        ("step", {"h": -1}, "positive"),
        ("step", {"hh": 1}, "unknown field"),
        ("set", {"nope": 1}, "unknown variable"),
        ("set", {"m_p": "x"}, "Real"),
    ]:
        with pytest.raises(RuntimeError, match=needle):
            fmu.call(key, payload)
    replies = fmu.s.get(f"{fmu.p}/step", payload=b"{broken", timeout=5.0)
    errs = [r.err.payload.to_string() for r in replies if r.err is not None]
    assert errs and "malformed JSON" in json.loads(errs[0])["error"]
    assert p.poll() is None
    assert fmu.step(1e-3)["time"] == 1e-3
