"""The proxy FMU (`wheelbot proxy-fmu`) from fmpy, with the bridge in
another process: validation, the whole vertical jump bit for bit against
the local FMU, one driver per instance, FMU states, bad calls through
ctypes, and the failure paths (no bridge, the bridge killed mid-run, the
link dropped mid-step, a router's access control)."""

import contextlib
import ctypes as C
import json
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import zipfile

import numpy as np
import zenoh
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard, fmi2Error
from fmpy.validation import validate_fmu

import fmi2_ctypes as F
from conftest import ROOT

sys.path.insert(0, str(ROOT / "examples"))
from zenoh_step import client_config  # noqa: E402

BIN = ROOT / "target" / "release"
TIMEOUT = 2.0  # the proxies' call timeout here (s)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module", autouse=True)
def built():
    # The selection of `cargo test --workspace` (scripts/test.sh builds it
    # first): a no-op there, and no second build of Zenoh with other features.
    subprocess.run(["cargo", "build", "--release", "-q", "--workspace", "--all-targets"], cwd=ROOT, check=True)


class Bridge:
    """`wheelbot bridge` as a process on a free loopback port (or `port`)."""

    def __init__(self, fmu_path, prefix, *extra, config=None, port=None):
        self.port = port or free_port()
        self.prefix = prefix
        net = ["--config", str(config)] if config else ["--listen", f"tcp/127.0.0.1:{self.port}"]
        self.p = subprocess.Popen(
            [str(BIN / "wheelbot"), "bridge", "--fmu", fmu_path, "--key", prefix, *net, *extra],
            stderr=subprocess.PIPE, text=True,
        )

    def pack(self, out, *extra, connect=None, timeout=TIMEOUT):
        """Packs a proxy FMU of this bridge's instance (retrying while the
        bridge comes up)."""
        args = [str(BIN / "wheelbot"), "proxy-fmu", "--key", self.prefix, "--out", str(out),
                "--timeout", str(timeout), "--connect-timeout", "2", *extra]
        if not any(a == "--config" for a in extra):
            args += ["--connect", connect or f"tcp/127.0.0.1:{self.port}"]
        deadline = time.time() + 30
        while True:
            r = subprocess.run(args, capture_output=True, text=True)
            if r.returncode == 0:
                return str(out)
            if time.time() > deadline or self.p.poll() is not None:
                self.stop()
                pytest.fail(f"packing the proxy failed: {r.stderr}\nbridge: {self.p.stderr.read()}")

    def stop(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            self.p.wait(timeout=10)
        return self.p.stderr.read()


@pytest.fixture(scope="module")
def served(fmu_path, tmp_path_factory):
    b = Bridge(fmu_path, "wheelbot/pyproxy")
    proxy = b.pack(tmp_path_factory.mktemp("proxy") / "Remote.fmu")
    yield b, proxy
    assert "terminated and freed" in b.stop()


def slave(fmu, name="tool"):
    md = read_model_description(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    return md, s


def start(s, md, **ints):
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.instantiate()
    for k, v in ints.items():
        s.setInteger([vr[k]], [v])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return vr


def test_fmpy_validates_the_proxy_and_its_variables_are_the_served_fmus(served, fmu_path):
    _, proxy = served
    assert validate_fmu(proxy) == []
    mine, theirs = read_model_description(proxy), read_model_description(fmu_path)
    assert mine.guid == theirs.guid and mine.modelName == theirs.modelName
    assert mine.coSimulation.modelIdentifier == "WheelbotProxy"
    key = lambda v: (v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.start, v.initial)
    assert [key(v) for v in mine.modelVariables] == [key(v) for v in theirs.modelVariables]
    assert [u.name for u in mine.unitDefinitions] == [u.name for u in theirs.unitDefinitions]
    assert len(mine.outputs) == len(theirs.outputs)


@pytest.mark.parametrize("contact_model", [0, 1])
def test_simulate_fmu_through_the_proxy_equals_the_local_fmu_bit_for_bit(served, fmu_path, contact_model):
    _, proxy = served
    kw = dict(start_values={"reference": 1, "contact_model": contact_model}, output_interval=1e-3, stop_time=8.0)
    remote, local = simulate_fmu(proxy, **kw), simulate_fmu(fmu_path, **kw)
    assert remote.dtype.names == local.dtype.names
    assert len(remote) == len(local) > 5000
    for n in local.dtype.names:
        assert np.array_equal(remote[n], local[n]), n
    if contact_model == 0:
        # The paper's model ends at the landing (fmi2Discard, terminated), as locally.
        assert remote["time"][-1] == local["landing_time"][-1] < 6.0
    else:
        # The full one runs to the stop time through its impacts.
        assert remote["time"][-1] == 8.0 and remote["landings"][-1] >= 2


def test_one_driver_per_instance_others_may_watch(served):
    b, proxy = served
    md, first = slave(proxy, "first")
    start(first, md, reference=1)
    first.doStep(0.0, 1e-3)
    _, second = slave(proxy, "second")
    with pytest.raises(Exception, match="instantiate"):
        second.instantiate()
    # Watching stays open to anyone.
    with zenoh.open(client_config(f"tcp/127.0.0.1:{b.port}")) as z:
        st = [r.ok for r in z.get(f"{b.prefix}/@/status", timeout=5.0)][0]
        status = json.loads(st.payload.to_string())
        assert status["driver"].startswith("proxy-") and status["steps"] >= 1
        errs = [r.err for r in z.get(f"{b.prefix}/step", payload="0.001", timeout=5.0)]
        assert errs[0] is not None and "driven by" in errs[0].payload.to_string()
    first.terminate()
    first.freeInstance()
    # Released: the next tool drives.
    _, third = slave(proxy, "third")
    start(third, md, reference=1)
    third.doStep(0.0, 1e-3)
    third.terminate()
    third.freeInstance()


def test_fmu_states_through_the_proxy_roll_back_exactly(served):
    _, proxy = served
    md, s = slave(proxy)
    vr = start(s, md, reference=1)
    x = [vr["x"], vr["psi_dot"]]
    t, h = 0.0, 1e-3
    for _ in range(100):
        s.doStep(t, h)
        t += h
    state = s.getFMUState()
    saved_t = t
    blob = s.serializeFMUState(state)
    after = []
    for _ in range(100):
        s.doStep(t, h)
        t += h
        after.append(s.getReal(x))
    s.setFMUState(state)
    t = saved_t
    again = []
    for _ in range(100):
        s.doStep(t, h)
        t += h
        again.append(s.getReal(x))
    assert again == after
    # A serialized state restores too (the bridge holds it).
    s.freeFMUState(state)
    s.setFMUState(s.deserializeFMUState(blob))
    s.doStep(saved_t, h)
    assert s.getReal(x) == after[0]
    s.terminate()
    s.freeInstance()


def test_bad_calls_answer_fmi2Error_and_change_nothing(served):
    _, proxy = served
    md = read_model_description(proxy)
    d = extract(proxy)
    lib = F.Binary(f"{d}/binaries/linux64/WheelbotProxy.so")
    res = f"file://{d}/resources".encode()
    assert lib.fmi2Instantiate(b"bad", F.fmi2CoSimulation, b"{wrong-guid}", res, C.byref(lib.callbacks), 0, 0) is None
    assert any("GUID" in m[4] for m in lib.errors())
    assert lib.fmi2Instantiate(b"bad", F.fmi2CoSimulation, md.guid.encode(), None, C.byref(lib.callbacks), 0, 0) is None
    c = lib.fmi2Instantiate(b"bad", F.fmi2CoSimulation, md.guid.encode(), res, C.byref(lib.callbacks), 0, 0)
    assert c
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out = F.reals(0.0)
    assert lib.fmi2DoStep(c, 0.0, 1e-3, 1) == F.fmi2Error  # before initialisation
    assert lib.fmi2GetReal(None, F.vrs(vr["x"]), 1, out) == F.fmi2Error
    assert lib.fmi2GetReal(C.c_void_p(0xDEAD), F.vrs(vr["x"]), 1, out) == F.fmi2Error
    assert lib.fmi2SetReal(c, F.vrs(999999), 1, F.reals(1.0)) == F.fmi2Error
    assert lib.fmi2SetReal(c, None, 1, F.reals(1.0)) == F.fmi2Error
    assert lib.fmi2SetReal(c, F.vrs(vr["psi_dot_ref"]), 1, F.reals(float("nan"))) == F.fmi2Error
    assert lib.fmi2SetInteger(c, F.vrs(vr["reference"]), 1, F.ints(1)) == F.fmi2OK
    assert lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == F.fmi2OK
    assert lib.fmi2EnterInitializationMode(c) == F.fmi2OK
    assert lib.fmi2ExitInitializationMode(c) == F.fmi2OK
    assert lib.fmi2DoStep(c, 0.0, float("nan"), 1) == F.fmi2Error
    assert lib.fmi2DoStep(c, 0.0, -1e-3, 1) == F.fmi2Error
    # A fixed parameter while running: the bridge refuses, nothing changed.
    assert lib.fmi2SetReal(c, F.vrs(vr["m_p"]), 1, F.reals(0.2)) == F.fmi2Error
    assert any("fixed" in m[4] for m in lib.errors())
    assert lib.fmi2DoStep(c, 0.0, 1e-3, 1) == F.fmi2OK
    assert lib.fmi2GetReal(c, F.vrs(vr["x"]), 1, out) == F.fmi2OK and out[0] != 0.0
    assert lib.fmi2GetDirectionalDerivative(c, None, 0, None, 0, None, None) == F.fmi2Error
    lib.fmi2FreeInstance(c)
    lib.fmi2FreeInstance(c)  # a freed instance: ignored, no crash


def rezip(src, dst, edits):
    """Copies an FMU, replacing entries (name -> text)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename in edits:
                data = edits[item.filename].encode()
            zout.writestr(item, data)
    return str(dst)


def test_no_bridge_at_instantiate_returns_null_with_the_reason(served, tmp_path):
    _, proxy = served
    dead = free_port()
    nowhere = rezip(proxy, tmp_path / "Nowhere.fmu", {"resources/zenoh.json5": json.dumps({
        "mode": "peer", "connect": {"endpoints": [f"tcp/127.0.0.1:{dead}"]},
        "listen": {"endpoints": ["tcp/127.0.0.1:0"]}, "scouting": {"multicast": {"enabled": False}}})})
    md = read_model_description(nowhere)
    d = extract(nowhere)
    lib = F.Binary(f"{d}/binaries/linux64/WheelbotProxy.so")
    t0 = time.monotonic()
    c = lib.fmi2Instantiate(b"tool", F.fmi2CoSimulation, md.guid.encode(), f"file://{d}/resources".encode(),
                            C.byref(lib.callbacks), 0, 0)
    waited = time.monotonic() - t0
    assert c is None
    # Within the connect timeout of the packed settings (2 s), not forever.
    assert waited < 2.0 + 1.0, waited
    text = " ".join(m[4] for m in lib.errors())
    assert f"no bridge answers wheelbot/pyproxy/describe" in text and str(dead) in text, text


def test_killing_the_bridge_mid_run_gives_fmi2Error_within_the_timeout(fmu_path, tmp_path):
    b = Bridge(fmu_path, "wheelbot/pykill")
    proxy = b.pack(tmp_path / "Kill.fmu")
    md, s = slave(proxy)
    start(s, md, reference=1)
    t = 0.0
    for _ in range(50):
        s.doStep(t, 1e-3)
        t += 1e-3
    b.p.kill()
    b.p.wait()
    t0 = time.monotonic()
    with pytest.raises(FMICallException) as e:
        s.doStep(t, 1e-3)
    assert e.value.status == fmi2Error
    assert time.monotonic() - t0 < TIMEOUT + 1e-3 + 1.0
    # Only reset, restore or free after that; freeing is bounded too.
    t0 = time.monotonic()
    s.freeInstance()
    assert time.monotonic() - t0 < 3 * 2.0


class Link:
    """A TCP forwarder between the proxy and the bridge that can go
    silent (keeps the connections open, forwards nothing): a dropped link
    as the proxy sees it, on loopback."""

    def __init__(self, target_port):
        self.port = free_port()
        self.target = target_port
        self.silent = threading.Event()
        self.srv = socket.create_server(("127.0.0.1", self.port))
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                a, _ = self.srv.accept()
            except OSError:
                return
            b = socket.create_connection(("127.0.0.1", self.target))
            for x, y in ((a, b), (b, a)):
                threading.Thread(target=self._pump, args=(x, y), daemon=True).start()

    def _pump(self, x, y):
        while True:
            try:
                data = x.recv(65536)
            except OSError:
                return
            if not data:
                return
            while self.silent.is_set():
                time.sleep(0.05)  # hold everything: nothing arrives, nothing closes
            try:
                y.sendall(data)
            except OSError:
                return


def test_a_dropped_link_mid_step_gives_fmi2Error_within_the_timeout(fmu_path, tmp_path):
    b = Bridge(fmu_path, "wheelbot/pylink")
    link = Link(b.port)
    proxy = b.pack(tmp_path / "Link.fmu", connect=f"tcp/127.0.0.1:{link.port}")
    md, s = slave(proxy)
    start(s, md, reference=1)
    t = 0.0
    for _ in range(50):
        s.doStep(t, 1e-3)
        t += 1e-3
    link.silent.set()
    t0 = time.monotonic()
    with pytest.raises(FMICallException) as e:
        s.doStep(t, 1e-3)
    waited = time.monotonic() - t0
    assert e.value.status == fmi2Error
    assert TIMEOUT - 0.1 < waited < TIMEOUT + 1.0, waited
    t0 = time.monotonic()
    s.freeInstance()
    # Each tidying-up request waits at most 2 s, and the first failure ends them.
    assert time.monotonic() - t0 < 2.0 + 1.0 + 2.0
    link.silent.clear()
    b.stop()


def router_config(tmp_path, name, port, user, password):
    text = (ROOT / "examples" / "zenoh" / "bridge-client.json5").read_text()
    text = text.replace("tcp/127.0.0.1:7447", f"tcp/127.0.0.1:{port}")
    text = text.replace('user: "bridge", password: "bridge-secret"', f'user: "{user}", password: "{password}"')
    assert f'"{user}"' in text
    p = tmp_path / name
    p.write_text(text)
    return p


def test_through_a_router_with_access_control_the_operator_drives_and_the_viewer_cannot(fmu_path, tmp_path):
    port = free_port()
    zdir = ROOT / "examples" / "zenoh"
    router = subprocess.Popen(
        [str(BIN / "examples" / "router"), str(zdir / "router.json5"), f"tcp/127.0.0.1:{port}", str(zdir / "users.txt")],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        assert router.stdout.readline().strip() == "ready"
        b = Bridge(fmu_path, "wheelbot/wheel1", config=router_config(tmp_path, "bridge.json5", port, "bridge", "bridge-secret"))
        op = b.pack(tmp_path / "Operator.fmu", "--config", str(router_config(tmp_path, "op.json5", port, "operator", "operator-secret")))
        viewer = b.pack(tmp_path / "Viewer.fmu", "--config", str(router_config(tmp_path, "v.json5", port, "viewer", "viewer-secret")))
        kw = dict(start_values={"reference": 1}, output_interval=1e-3, stop_time=6.0)
        remote, local = simulate_fmu(op, **kw), simulate_fmu(fmu_path, **kw)
        assert len(remote) == len(local) > 5000
        for n in local.dtype.names:
            assert np.array_equal(remote[n], local[n]), n
        # The viewer may describe (its proxy was packed) but not drive.
        with pytest.raises(Exception, match="instantiate"):
            simulate_fmu(viewer, stop_time=0.01)
        assert "terminated and freed" in b.stop()
    finally:
        router.stdin.close()
        router.wait(timeout=10)


# ---------------------------------------------------------------------------
# The proxy behaves like the local FMU after calls that fail (the red team
# of issue 12): a refused call changes nothing and the run goes on, status
# functions answer the same, serialized states name the bridge run, and
# fmi2Reset recovers after the bridge restarted.

class Raw:
    """One FMU binary through ctypes, so that every call's status is seen
    (fmpy raises at the first error)."""

    def __init__(self, fmu, name):
        self.md = read_model_description(fmu)
        self.dir = extract(fmu)
        self.lib = F.Binary(f"{self.dir}/binaries/linux64/{self.md.coSimulation.modelIdentifier}.so")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.c = self.lib.fmi2Instantiate(name.encode(), F.fmi2CoSimulation, self.md.guid.encode(),
                                          f"file://{self.dir}/resources".encode(), C.byref(self.lib.callbacks), 0, 1)
        assert self.c, self.lib.errors()

    def real(self, *names):
        out = F.reals(*[0.0] * len(names))
        assert self.lib.fmi2GetReal(self.c, F.vrs(*[self.vr[n] for n in names]), len(names), out) == F.fmi2OK
        return list(out)

    def set_real(self, name, x):
        return self.lib.fmi2SetReal(self.c, F.vrs(self.vr[name]), 1, F.reals(x))

    def set_int(self, name, i):
        return self.lib.fmi2SetInteger(self.c, F.vrs(self.vr[name]), 1, F.ints(i))

    def step(self, t, h):
        return self.lib.fmi2DoStep(self.c, t, h, 1)

    def free(self):
        self.lib.fmi2FreeInstance(self.c)


@contextlib.contextmanager
def both(fmu_path, proxy):
    """The local FMU and the proxy, freed whatever happens (the proxy's
    claim would keep the next test's proxy out)."""
    pair = [Raw(fmu_path, "local")]
    try:
        pair.append(Raw(proxy, "proxy"))
        yield pair
    finally:
        for fmu in pair:
            fmu.free()


def test_a_refused_set_or_step_through_the_proxy_leaves_the_run_going_as_locally(served, fmu_path):
    _, proxy = served
    h = 1e-3
    runs = {}
    with both(fmu_path, proxy) as pair:
        for fmu in pair:
            run_after_refusals(fmu, h, runs)
    local, remote = runs["WheelPendulum"], runs["WheelbotProxy"]
    assert local[0][:7] == [F.fmi2Error, F.fmi2Error, F.fmi2OK, F.fmi2OK, F.fmi2OK, F.fmi2Error, F.fmi2Error]
    assert remote == local


def run_after_refusals(fmu, h, runs):
    statuses = []
    L = fmu.lib
    assert L.fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0) == F.fmi2OK
    assert L.fmi2EnterInitializationMode(fmu.c) == F.fmi2OK
    statuses.append(fmu.set_real("m_p", -1.0))  # outside its min/max
    statuses.append(fmu.set_int("reference", 99))
    statuses.append(fmu.set_int("reference", 1))
    statuses.append(L.fmi2ExitInitializationMode(fmu.c))
    statuses.append(fmu.step(0.0, h))
    statuses.append(fmu.step(5.0, h))  # not the communication point
    statuses.append(fmu.step(h, float("nan")))
    t = h
    for _ in range(50):
        statuses.append(fmu.step(t, h))
        t += h
    runs[fmu.md.coSimulation.modelIdentifier] = (statuses, fmu.real("x", "psi_dot", "m_p"))


def test_status_functions_answer_as_the_local_fmus(served, fmu_path):
    _, proxy = served
    answers = {}
    with both(fmu_path, proxy) as pair:
        for fmu in pair:
            answers[fmu.md.coSimulation.modelIdentifier] = status_answers(fmu)
    local = answers["WheelPendulum"]
    assert local[0] == (F.fmi2OK, F.fmi2OK) and local[1] == F.fmi2Discard
    assert answers["WheelbotProxy"] == local


def status_answers(fmu):
    L, c = fmu.lib, fmu.c
    assert L.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == F.fmi2OK
    assert L.fmi2EnterInitializationMode(c) == F.fmi2OK
    assert L.fmi2ExitInitializationMode(c) == F.fmi2OK
    assert fmu.step(0.0, 1e-3) == F.fmi2OK
    st, i, r, b, sp = F.ints(-1), F.ints(-1), F.reals(-1.0), F.ints(-1), C.c_char_p()
    a = [
        (L.fmi2GetStatus(c, F.fmi2DoStepStatus, st), st[0]),
        L.fmi2GetStatus(c, F.fmi2PendingStatus, st),
        L.fmi2GetStatus(c, 99, st),
        L.fmi2GetIntegerStatus(c, F.fmi2DoStepStatus, i),
        (L.fmi2GetRealStatus(c, F.fmi2LastSuccessfulTime, r), r[0]),
        L.fmi2GetRealStatus(c, F.fmi2DoStepStatus, r),
        (L.fmi2GetBooleanStatus(c, F.fmi2Terminated, b), b[0]),
        L.fmi2GetBooleanStatus(c, F.fmi2PendingStatus, b),
        L.fmi2GetStringStatus(c, F.fmi2PendingStatus, C.byref(sp)),
        L.fmi2GetStatus(c, F.fmi2DoStepStatus, None),
        fmu.step(1e-3, 1e-3),
    ]
    return a


def raw_state(fmu):
    s = C.c_void_p()
    assert fmu.lib.fmi2GetFMUstate(fmu.c, C.byref(s)) == F.fmi2OK
    n = C.c_size_t()
    assert fmu.lib.fmi2SerializedFMUstateSize(fmu.c, s, C.byref(n)) == F.fmi2OK
    buf = C.create_string_buffer(n.value)
    assert fmu.lib.fmi2SerializeFMUstate(fmu.c, s, buf, n.value) == F.fmi2OK
    return s, buf.raw


def deserialize(fmu, blob):
    s = C.c_void_p()
    return fmu.lib.fmi2DeSerializeFMUstate(fmu.c, blob, len(blob), C.byref(s)), s


def initialized(fmu, reference=1):
    L = fmu.lib
    assert fmu.set_int("reference", reference) == F.fmi2OK
    assert L.fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0) == F.fmi2OK
    assert L.fmi2EnterInitializationMode(fmu.c) == F.fmi2OK
    assert L.fmi2ExitInitializationMode(fmu.c) == F.fmi2OK


class Restartable:
    """A bridge that the test kills and starts again on the same port; the
    one running at the end is stopped, and the proxy freed, whatever
    happens."""

    def __init__(self, fmu_path, prefix, tmp_path, name):
        self.fmu_path, self.prefix = fmu_path, prefix
        self.bridge = Bridge(fmu_path, prefix)
        self.proxy = self.bridge.pack(tmp_path / f"{name}.fmu")
        self.fmu = None

    def restart(self):
        port = self.bridge.port
        self.bridge.p.kill()
        self.bridge.p.wait()
        self.bridge = Bridge(self.fmu_path, self.prefix, port=port)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.fmu is not None:
            self.fmu.free()
        self.bridge.stop()


def reset_once_reconnected(fmu):
    """fmi2Reset until the proxy's session has found the restarted bridge."""
    deadline = time.time() + 20
    while fmu.lib.fmi2Reset(fmu.c) != F.fmi2OK:
        assert time.time() < deadline, fmu.lib.errors()[-3:]
        time.sleep(0.2)


def test_serialized_states_carry_a_checksum_and_the_bridge_run(fmu_path, tmp_path):
    with Restartable(fmu_path, "wheelbot/pystates", tmp_path, "States") as r:
        fmu = r.fmu = Raw(r.proxy, "states")
        initialized(fmu)
        for k in range(10):
            assert fmu.step(k * 1e-3, 1e-3) == F.fmi2OK
        _, blob = raw_state(fmu)
        # Any damaged byte is refused, the good bytes restore.
        for i in (0, 8, 20, 30, len(blob) - 1):
            bad = bytearray(blob)
            bad[i] ^= 0x01
            assert deserialize(fmu, bytes(bad))[0] == F.fmi2Error, i
        assert any("damaged" in m[4] or "not a serialized state" in m[4] for m in fmu.lib.errors())
        status, old = deserialize(fmu, blob)
        assert status == F.fmi2OK
        # The bridge restarts on the same endpoint: its states are gone, and
        # ids start again at 1, so the old reference must not restore anything.
        r.restart()
        reset_once_reconnected(fmu)
        initialized(fmu)
        for k in range(20):
            assert fmu.step(k * 1e-3, 1e-3) == F.fmi2OK
        raw_state(fmu)  # this run's state 1
        assert fmu.lib.fmi2SetFMUstate(fmu.c, old) == F.fmi2Error
        assert "another run of the bridge" in fmu.lib.errors()[-1][4]
        assert deserialize(fmu, blob)[0] == F.fmi2Error
        assert "another run of the bridge" in fmu.lib.errors()[-1][4]
        # Still at t = 0.02: the refusals changed nothing.
        assert fmu.step(0.02, 1e-3) == F.fmi2OK


def test_fmi2Reset_after_a_bridge_restart_claims_again_and_the_run_starts_over(fmu_path, tmp_path):
    with Restartable(fmu_path, "wheelbot/pyrestart", tmp_path, "Restart") as r:
        fmu = r.fmu = Raw(r.proxy, "restart")
        initialized(fmu)
        assert fmu.step(0.0, 1e-3) == F.fmi2OK
        r.restart()
        assert fmu.step(1e-3, 1e-3) == F.fmi2Error
        reset_once_reconnected(fmu)
        initialized(fmu)
        assert fmu.step(0.0, 1e-3) == F.fmi2OK
        with zenoh.open(client_config(f"tcp/127.0.0.1:{r.bridge.port}")) as z:
            st = json.loads([x.ok for x in z.get("wheelbot/pyrestart/@/status", timeout=5.0)][0].payload.to_string())
        assert st["driver"].startswith("proxy-") and st["steps"] == 1, st
