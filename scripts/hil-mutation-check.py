#!/usr/bin/env python3
"""Re-opens each fix of issue 10 on the HIL host in turn and runs the test
meant to catch it: each must fail (a test that cannot fail tests nothing).
Run from the repository root: python3 scripts/hil-mutation-check.py [NAME...]
Not part of CI (it rebuilds the tests once per fix, a few minutes)."""
# Re-opens each fix in turn and runs the test meant to catch it: each must fail.
import os
import subprocess
import sys

os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
M = [
 # (The round's own test of a stale reply is no longer a fix of its own
 # since stop 16: a re-request replaces the request it repeats and a
 # round drains what came before it, so a reply read in a round on an id
 # still unanswered is always that round's; the two entries below re-open
 # those.)
 ("stale duplicates", "hil/src/driver.rs",
  "        self.drain(&ids, &tys, &names)?;", "",
  "host_faults", "a_late_reply"),
 ("non-finite estimates", "hil/src/driver.rs",
  "        let why = if !x.is_finite() {", "        return Ok(());\n        #[allow(unreachable_code)]\n        let why = if !x.is_finite() {",
  "host_faults", "estimate_is_a_fault"),
 ("IDLE with a guessed hash", "hil/src/driver.rs",
  "            None => IdleOutcome::NotSent,", "            None => { let _ = self.bus.send(&Frame::remote(frame_id(self.opts.node, FIRMWARES[0].hash8(), FIRMWARES[0].id(Ep::Idle)), 0)); IdleOutcome::Sent }",
  "host_faults", "does_not_answer_the_hash"),
 ("claimed IDLE", "hil/src/driver.rs",
  "                    Err(e) => IdleOutcome::SendFailed(e.to_string()),", "                    Err(_) => IdleOutcome::Sent,",
  "host_faults", "could_not_be_sent"),
 ("clamp", "hil/src/driver.rs",
  "        let clamped = x.clamp(-limit, limit);", "        let clamped = x;",
  "host_faults", "clamped"),
 ("watchdog timeout read back", "hil/src/driver.rs",
  "        if !(got > 0.0 && got <= want + eps && got > want - tick - eps) {", "        if false && !(got > 0.0 && got <= want + eps && got > want - tick - eps) {",
  "host_faults", "ignores_is_refused"),
 ("sensor errors read", "hil/src/error.rs",
  "            onboard_sensor: b[3],", "            onboard_sensor: 0,",
  "host_faults", "sensor_error"),
 ("lateness bound", "hil/src/plant.rs",
  "        if late > self.max_lateness {", "        if false && late > self.max_lateness {",
  "host_faults", "falls_behind"),
 ("a run starts at rest", "hil/src/plant.rs",
  "        if meas.psi_dot.abs() > AT_REST_PSI_DOT {", "        if false && meas.psi_dot.abs() > AT_REST_PSI_DOT {",
  "host_faults", "not_at_rest"),
 ("time i*h", "hil/src/plant.rs",
  "        self.base + self.n as f64 * self.h", "        (0..self.n).fold(self.base, |t, _| t + self.h)",
  "host_faults", "switches_on_the_step"),
 # The red team's findings (issue 10, second round).
 ("missed reads within the watchdog", "hil/src/driver.rs",
  "        if blind > wd * (1.0 + 1e-9) {", "        if false && blind > wd * (1.0 + 1e-9) {",
  "link_faults", "options_that_would_hold"),
 ("no frame after a watchdog of unanswered requests", "hil/src/driver.rs",
  "            if blind >= self.watchdog() {", "            if false && blind >= self.watchdog() {",
  "link_faults", "hears_nothing"),
 ("reads before writes", "hil/src/driver.rs",
  "        if state == STATE_CL_CONTROL {\n            return Err(HilError::Busy", "        if false && state == STATE_CL_CONTROL {\n            return Err(HilError::Busy",
  "link_faults", "connect_reads_before_it_writes"),
 ("consistent readings", "hil/src/plant.rs",
  "        self.check_consistent(&m, round).map_err(Self::hw)?;", "        let _ = &round;",
  "link_faults", "position_does_not_follow"),
 ("waits in slices", "hil/src/driver.rs",
  "break;\n                }\n                let Some(f) = self.recv_frame(left.min(WAIT_SLICE))? else {", "break;\n                }\n                let Some(f) = self.recv_frame(left)? else {",
  "hil_run_cli", "a_signal_ends_a_wait"),
 ("steps done, not steps tried", "hil/src/bin/hil_run.rs",
  "        \"steps\": done,", "        \"steps\": s.steps,",
  "hil_run_cli", "the_summary_counts"),
 # Found in UML on a starved host (stop 16).
 ("a malformed frame that answers no request", "hil/src/driver.rs",
  "        let value = Value::decode(tys[j], f.payload()).map_err(|e| HilError::MalformedReply {",
  "        let value = Value::decode(tys[j], f.payload()).or_else(|e| if self.rounds.received(f.id) == Reply::Current { Err(e) } else { Ok(Value::F32(0.0)) }).map_err(|e| HilError::MalformedReply {",
  "host_faults", "answers_no_request"),
 ("a re-request replaces the request it repeats", "hil/src/rounds.rs",
  "        self.waiting.retain(|&(i, _)| i != id);", "",
  "host_faults", "one_lost_reply"),
 ("rounds drain what came before their requests", "hil/src/driver.rs",
  "        self.drain(&ids, &tys, &names)?;", "",
  "host_faults", "came_between_rounds"),
 ("a state the firmware does not have", "hil/src/driver.rs",
  "            if *ep == Ep::State && v.as_f64() > f64::from(STATE_CL_CONTROL) {", "            if false {",
  "host_faults", "firmware_does_not_have"),
 ("a second device mid-run", "hil/src/driver.rs",
  "            if self.rounds_with_extra >= EXTRA_ROUNDS {", "            if false {",
  "host_faults", "appears_mid_run"),
 ("a second device at connect", "hil/src/driver.rs",
  "        if let Err(e) = t.no_second_answer(hash_id) {", "        if let Err(e) = Ok::<(), HilError>(()) {",
  "host_faults", "two_devices_on_one_node_id"),
 ("lateness bound checked with the arguments", "hil/src/bin/hil_run.rs",
  "        within(\"max-lateness\", m, 1e-4, a.watchdog)", "        within(\"max-lateness\", m, 0.0, 1e9)",
  "hil_run_cli", "bad_settings"),
]
only = sys.argv[1:]
failed_to_fail = []
for name, path, old, new, test, filt in M:
    if only and name not in only: continue
    src = open(path).read()
    assert old in src, (name, old)
    open(path, "w").write(src.replace(old, new, 1))
    try:
        r = subprocess.run(["cargo", "test", "--release", "-q", "-p", "wheelbot-hil", "--test", test, "--", filt],
                           capture_output=True, text=True)
        out = r.stdout + r.stderr
        lines = [l for l in out.splitlines() if "panicked" in l or "assert" in l or l.startswith("test ")]
        print(f"== {name}: {'FAILS (good)' if r.returncode != 0 else 'PASSES (bad)'}")
        if r.returncode == 0:
            failed_to_fail.append(name)
        for l in lines[:4]: print("   ", l[:300])
    finally:
        open(path, "w").write(src)
sys.exit(1 if failed_to_fail else 0)
