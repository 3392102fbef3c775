//! The proxy FMU loaded by our own importer (fmi-import) in front of a
//! bridge in the same process: the vertical jump equals the local FMU's
//! bit for bit, every step's status and outputs; a second driver is
//! refused; a stopped bridge turns the next call into an error at once.

use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use wheelbot_bridge::proxy_pack::{run, ProxyArgs};
use wheelbot_bridge::{default_config, Bridge, Options};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn fmu_path() -> PathBuf {
    let p = std::env::var_os("WHEELBOT_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target/fmu/WheelPendulum.fmu"));
    assert!(
        p.exists(),
        "{} is missing: cargo run --release -p fmu",
        p.display()
    );
    p
}

/// The proxy's shared library. `cargo test` does not build a package's
/// cdylib, and building it from here would resolve features differently
/// from the running test (and compile Zenoh again): scripts/test.sh builds
/// it first with `cargo build --release --workspace --all-targets`, the
/// same selection as `cargo test --workspace`.
fn library() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let so = exe
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("libwheelbot_proxy.so");
    let built = std::fs::metadata(&so).and_then(|m| m.modified());
    let newest_source = ["proxy-fmu/src", "bridge-protocol/src"]
        .iter()
        .flat_map(|d| std::fs::read_dir(workspace().join(d)).unwrap())
        .filter_map(|e| e.ok()?.metadata().ok()?.modified().ok())
        .max()
        .unwrap();
    match built {
        Ok(t) if t >= newest_source => so,
        _ => panic!(
            "{} is missing or older than its sources: build it with \
             `cargo build --release --workspace --all-targets`",
            so.display()
        ),
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn serve(prefix: &str) -> (Bridge, String) {
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let mut o = Options::new(fmu_path(), prefix, default_config(&ep).unwrap());
    o.start_values.insert("reference".into(), json!(1));
    (Bridge::start(o).unwrap(), ep)
}

fn pack(prefix: &str, ep: &str, out: &Path) {
    run(&ProxyArgs {
        key: prefix.into(),
        out: out.into(),
        connect: ep.into(),
        config: None,
        timeout: 2.0,
        connect_timeout: 2.0,
        library: Some(library()),
    })
    .unwrap();
}

fn outputs(inst: &fmi_import::Instance) -> Vec<u64> {
    inst.description()
        .output_variables()
        .map(|v| match v.value_type {
            fmi_import::ValueType::Real => {
                inst.get_real(&[v.value_reference]).unwrap()[0].to_bits()
            }
            _ => inst.get_integer(&[v.value_reference]).unwrap()[0] as u64,
        })
        .collect()
}

#[test]
fn the_jump_through_the_proxy_is_the_local_fmus_bit_for_bit() {
    let prefix = "wheelbot/rs-proxy";
    let (bridge, ep) = serve(prefix);
    let dir = tempfile::tempdir().unwrap();
    let remote_fmu = dir.path().join("Remote.fmu");
    pack(prefix, &ep, &remote_fmu);
    let remote = fmi_import::Fmu::open(&remote_fmu).unwrap();
    let local = fmi_import::Fmu::open(fmu_path()).unwrap();
    assert_eq!(remote.description().guid, local.description().guid);
    let (r, l) = (
        remote.instantiate("r", false, false).unwrap(),
        local.instantiate("l", false, false).unwrap(),
    );
    // Only one tool drives an instance.
    let e = remote
        .instantiate("second", false, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("driven by"), "{e}");
    for i in [&r, &l] {
        i.set_integer_by_name("reference", 1).unwrap();
        // The paper's contact model: the run ends (Discard) at the landing.
        i.set_integer_by_name("contact_model", 0).unwrap();
        i.initialize(0.0, None).unwrap();
    }
    assert_eq!(outputs(&r), outputs(&l));
    let (mut t, h) = (0.0, 1e-3);
    let mut steps = 0;
    loop {
        let (a, b) = (
            r.do_step(t, h, true).unwrap(),
            l.do_step(t, h, true).unwrap(),
        );
        assert_eq!(a, b, "status at t = {t}");
        assert_eq!(outputs(&r), outputs(&l), "outputs at t = {t}");
        steps += 1;
        if a == fmi_import::StepStatus::Discard {
            assert!(r.terminated().unwrap() && l.terminated().unwrap());
            assert_eq!(
                r.last_successful_time().unwrap(),
                l.last_successful_time().unwrap()
            );
            break;
        }
        t += h;
    }
    assert!(steps > 5000);
    drop(r);
    // Freed: the next tool may drive.
    let again = remote.instantiate("third", false, false).unwrap();
    // The bridge stops: the next call fails at once (no queryable), not at
    // the timeout.
    bridge.stop().unwrap();
    let t0 = Instant::now();
    assert!(again.initialize(0.0, None).is_err());
    assert!(t0.elapsed() < Duration::from_secs(2));
}
