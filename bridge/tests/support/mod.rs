//! Shared by the bridge tests: the FMU, free loopback ports, a bridge and
//! a client session on 127.0.0.1.

#![allow(dead_code)]

use serde_json::{Map, Value};
use std::path::PathBuf;
use std::time::Duration;
use wheelbot_bridge::client::client_config;
use wheelbot_bridge::served::Limits;
use wheelbot_bridge::{default_config, Bridge, Options, RemoteFmu};
use zenoh::{Session, Wait};

pub const TIMEOUT: Duration = Duration::from_secs(10);

pub fn fmu_path() -> PathBuf {
    let p = std::env::var_os("WHEELBOT_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../target/fmu/WheelPendulum.fmu"
            ))
        });
    assert!(
        p.exists(),
        "{} is missing: build it with `cargo run --release -p fmu`",
        p.display()
    );
    p
}

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

pub fn start(prefix: &str, sets: &[(&str, Value)], realtime: Option<f64>) -> (Bridge, u16) {
    let port = free_port();
    let opts = Options {
        fmu: fmu_path(),
        prefix: prefix.to_string(),
        instance: prefix.replace('/', "_"),
        config: default_config(&endpoint(port)).unwrap(),
        realtime,
        start_values: sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect::<Map<_, _>>(),
        python: None,
        limits: Default::default(),
    };
    (Bridge::start(opts).unwrap(), port)
}

pub fn client_session(port: u16) -> Session {
    zenoh::open(client_config(&endpoint(port)).unwrap())
        .wait()
        .unwrap()
}

pub fn remote(port: u16, prefix: &str) -> (Session, RemoteFmu) {
    let s = client_session(port);
    let r = RemoteFmu::connect(&s, prefix, TIMEOUT).unwrap();
    (s, r)
}

pub fn start_with(prefix: &str, sets: &[(&str, Value)], limits: Limits) -> (Bridge, u16) {
    start_fmu(prefix, &fmu_path(), sets, limits)
}

pub fn start_fmu(
    prefix: &str,
    fmu: &std::path::Path,
    sets: &[(&str, Value)],
    limits: Limits,
) -> (Bridge, u16) {
    let port = free_port();
    let mut opts = Options::new(fmu, prefix, default_config(&endpoint(port)).unwrap());
    opts.start_values = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    opts.limits = limits;
    (Bridge::start(opts).unwrap(), port)
}

/// An error reply: its message and its `kind` (`refused` when absent).
#[derive(Debug)]
pub struct Refusal {
    pub error: String,
    pub kind: String,
}

/// One query with a raw payload: the JSON reply, or the error reply.
pub fn ask(s: &Session, selector: &str, payload: &[u8]) -> Result<Value, Refusal> {
    let r = s
        .get(selector)
        .payload(payload.to_vec())
        .timeout(TIMEOUT)
        .wait()
        .unwrap();
    let reply = r
        .recv()
        .unwrap_or_else(|_| panic!("{selector}: no reply at all"));
    match reply.result() {
        Ok(sample) => {
            Ok(serde_json::from_slice(&sample.payload().to_bytes()).unwrap_or(Value::Null))
        }
        Err(e) => {
            let v: Value = serde_json::from_slice(&e.payload().to_bytes())
                .unwrap_or_else(|_| panic!("{selector}: not a bridge error reply"));
            Err(Refusal {
                error: v["error"].as_str().unwrap_or_default().to_string(),
                kind: v["kind"].as_str().unwrap_or("refused").to_string(),
            })
        }
    }
}

pub fn ok(s: &Session, selector: &str, payload: &[u8]) -> Value {
    ask(s, selector, payload).unwrap_or_else(|e| {
        panic!(
            "{selector} {}: refused: {e:?}",
            String::from_utf8_lossy(payload)
        )
    })
}

pub fn refusal(s: &Session, selector: &str, payload: &[u8]) -> Refusal {
    match ask(s, selector, payload) {
        Err(e) => e,
        Ok(v) => panic!(
            "{selector} {}: accepted: {v}",
            String::from_utf8_lossy(payload)
        ),
    }
}

/// WheelPendulum.fmu with `edits` (from, to) made to its
/// modelDescription.xml: the FMU never reads its description, so this is
/// an FMU whose description no longer says everything it checks.
pub fn patched_fmu(dir: &std::path::Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    use std::io::{Read, Write};
    let mut src = zip::ZipArchive::new(std::fs::File::open(fmu_path()).unwrap()).unwrap();
    let out = dir.join(name);
    let mut dst = zip::ZipWriter::new(std::fs::File::create(&out).unwrap());
    for i in 0..src.len() {
        let mut f = src.by_index(i).unwrap();
        let name = f.name().unwrap().into_owned();
        let mut data = Vec::new();
        f.read_to_end(&mut data).unwrap();
        if name == "modelDescription.xml" {
            let mut xml = String::from_utf8(data).unwrap();
            for (from, to) in edits {
                assert!(xml.contains(from), "the description has no {from}");
                xml = xml.replace(from, to);
            }
            data = xml.into_bytes();
        }
        dst.start_file(name, zip::write::SimpleFileOptions::default())
            .unwrap();
        dst.write_all(&data).unwrap();
    }
    dst.finish().unwrap();
    out
}
