//! The bounded fuzzing run CI makes on every push: 10^5 FMI calls over
//! four seeds, each call under the fuzzer's watchdog. `fmu-fuzz --help`
//! and the README say how to run it long.

mod support;
use std::process::Command;

#[test]
fn a_hundred_thousand_random_calls_find_nothing() {
    let out = Command::new(env!("CARGO_BIN_EXE_fmu-fuzz"))
        .args(["--fmu".as_ref(), support::fmu_path().as_os_str()])
        .args(["--seed", "1", "--seeds", "4", "--calls", "25000"])
        .args(["--call-timeout", "20"])
        .output()
        .expect("run fmu-fuzz");
    let text = String::from_utf8_lossy(&out.stdout);
    let json_start = text.find("\n{").map_or(0, |i| i + 1);
    let v: serde_json::Value =
        serde_json::from_str(&text[json_start..]).unwrap_or_else(|e| panic!("{e}: {text}"));
    eprintln!("{text}");
    assert_eq!(v["hangs"], 0, "{text}");
    assert_eq!(v["crashes"], 0, "{text}");
    assert_eq!(v["unexpected"], 0, "{text}");
    assert!(v["calls"].as_u64().unwrap() >= 100_000);
    // The run reached the interesting places, not only refusals.
    assert!(v["steps_ok"].as_u64().unwrap() > 1000, "{text}");
    assert!(v["steps_discard"].as_u64().unwrap() > 0, "{text}");
    assert!(v["states"].as_u64().unwrap() > 100, "{text}");
    // ... and state calls on instances whose state the oracle no longer
    // knows (after an accepted crafted state), whose bookkeeping the
    // end-of-run audit checks (about 10 to 20 per 10^5 calls).
    assert!(v["state_calls_unknown"].as_u64().unwrap() > 0, "{text}");
    assert!(out.status.success(), "{text}");
}
