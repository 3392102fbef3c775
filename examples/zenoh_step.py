"""Step the WheelPendulum FMU through the Zenoh bridge from Python.

    target/release/wheelbot bridge &              # serves wheelbot/wheel on tcp/127.0.0.1:7447
    .venv/bin/python examples/zenoh_step.py [--connect tcp/127.0.0.1:7447] [--key wheelbot/wheel] [--csv out.csv]

Sets `reference = 1` (the paper's vertical jump) and steps it `--step`
(1 ms) at a time to 8 s, or to the first landing where the FMU ends the run
(the paper's model, `contact_model = 0`), then prints the steps taken, the
first lift-off and landing, the landings counted and the hoop's x at the
end; `--csv` writes every step's outputs.
"""

import argparse
import csv
import json

import zenoh


class RemoteFmu:
    """The bridge's key space (see the README) as method calls."""

    def __init__(self, session, prefix, timeout=10.0):
        self.s, self.p, self.timeout = session, prefix.rstrip("/"), timeout
        self.time = 0.0
        self.description = self.call("describe")

    def call(self, key, payload=None):
        replies = self.s.get(f"{self.p}/{key}", payload=None if payload is None else json.dumps(payload),
                             timeout=self.timeout)
        for reply in replies:
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_string())
            raise RuntimeError(json.loads(reply.err.payload.to_string())["error"])
        raise TimeoutError(f"no reply from {self.p}/{key}")

    def set(self, **values):
        return self.call("set", values)

    def get(self, *names):
        return self.call("get", list(names))

    def step(self, h, **inputs):
        r = self.call("step", {"h": h, "inputs": inputs} if inputs else {"h": h})
        self.time = r["time"]
        return r


def client_config(connect):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def vertical_jump(fmu, h=1e-3, t_end=8.0):
    """Steps the vertical jump until `t_end` or the end of the run (the
    paper's contact model ends at the first landing); returns every step
    reply."""
    fmu.set(reference=1)
    rows = []
    for _ in range(round(t_end / h)):
        r = fmu.step(h)
        rows.append(r)
        if r["terminated"]:
            break
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447")
    ap.add_argument("--key", default="wheelbot/wheel")
    ap.add_argument("--step", type=float, default=1e-3)
    ap.add_argument("--csv", help="write every step's outputs here")
    a = ap.parse_args()
    with zenoh.open(client_config(a.connect)) as session:
        fmu = RemoteFmu(session, a.key)
        rows = vertical_jump(fmu, a.step)
    last = rows[-1]["outputs"]
    print(f"{len(rows)} steps to {rows[-1]['time']:.3f} s: first lift-off at {last['liftoff_time']:.9f} s, "
          f"first landing at {last['landing_time']:.9f} s, {last['landings']} landings, x = {last['x']:.4f} m")
    if a.csv:
        names = fmu.description["outputs"]
        with open(a.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time", *names])
            for r in rows:
                w.writerow([repr(r["time"]), *(repr(r["outputs"][n]) for n in names)])


if __name__ == "__main__":
    main()
