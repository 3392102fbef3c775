//! Shared by the integration tests and the benchmark: where the FMUs under
//! test come from, and how the ones we build ourselves are built.
//!
//! Missing prerequisites make the caller *fail* with instructions, never
//! skip: a test that silently does nothing proves nothing.
#![allow(dead_code)]

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The workspace root (the parent of this crate).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("fmi-import lives inside the workspace")
        .to_owned()
}

/// `WHEELBOT_FMU`, or else `<workspace>/target/fmu/WheelPendulum.fmu`.
/// Panics with build instructions when it does not exist.
pub fn wheel_pendulum_fmu() -> PathBuf {
    let path = match std::env::var_os("WHEELBOT_FMU") {
        Some(p) => PathBuf::from(p),
        None => workspace().join("target/fmu/WheelPendulum.fmu"),
    };
    assert!(
        path.is_file(),
        "WheelPendulum FMU not found at {}: build it with `cargo run --release -p fmu` \
         in {} (or point WHEELBOT_FMU at an existing WheelPendulum.fmu)",
        path.display(),
        workspace().display()
    );
    path
}

/// `WHEELBOT_PYTHON`, or else `<workspace>/.venv/bin/python`, which must
/// have pythonfmu installed. Panics with setup instructions when missing.
pub fn python() -> PathBuf {
    let path = match std::env::var_os("WHEELBOT_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => workspace().join(".venv/bin/python"),
    };
    let venv = workspace().join(".venv");
    let setup = format!(
        "create it with `python3 -m venv {v} && {v}/bin/pip install fmpy pythonfmu pytest numpy \
         matplotlib`, or set WHEELBOT_PYTHON to a Python that has pythonfmu",
        v = venv.display()
    );
    assert!(
        path.is_file(),
        "Python interpreter {} not found: {setup}",
        path.display()
    );
    path
}

/// Builds `tests/pyfmu/<class>.py` with `python -m pythonfmu build` into
/// `out_dir` and returns the `.fmu`.
pub fn build_pythonfmu(python: &Path, class: &str, out_dir: &Path) -> PathBuf {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/pyfmu")
        .join(format!("{class}.py"));
    let out = Command::new(python)
        .args(["-m", "pythonfmu", "build", "-f"])
        .arg(&script)
        .arg("-d")
        .arg(out_dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    assert!(
        out.status.success(),
        "`{} -m pythonfmu build -f {}` failed ({}); is pythonfmu installed in that \
         Python?\nstdout: {}\nstderr: {}",
        python.display(),
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let fmu = out_dir.join(format!("{class}.fmu"));
    assert!(fmu.is_file(), "pythonfmu did not produce {}", fmu.display());
    fmu
}

/// Our own trivial FMU (tests/trivial), compiled with the system C compiler
/// and zipped, once per process, into a directory under the target dir.
pub fn trivial_fmu() -> &'static Path {
    static FMU: OnceLock<PathBuf> = OnceLock::new();
    FMU.get_or_init(build_trivial)
}

/// The directory of this process's trivial FMU build.
fn trivial_dir() -> PathBuf {
    // Per process, so that test binaries running at once do not race.
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("trivial-{}", std::process::id()))
}

/// The trivial FMU's model description as shipped.
pub fn trivial_description() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/trivial/modelDescription.xml"),
    )
    .unwrap()
}

/// A variant of the trivial FMU: the same binary under `binary_name`
/// (None: left out) with the given model description, as `<name>.fmu`.
pub fn trivial_variant(name: &str, description: &str, binary_name: Option<&str>) -> PathBuf {
    let so = trivial_fmu().parent().unwrap().join("Trivial.so");
    let fmu = trivial_dir().join(format!("{name}.fmu"));
    let mut files = vec![(
        "modelDescription.xml".to_owned(),
        description.as_bytes().to_vec(),
    )];
    if let Some(b) = binary_name {
        files.push((
            format!("binaries/linux64/{b}.so"),
            std::fs::read(so).unwrap(),
        ));
    }
    write_zip(&fmu, &files);
    fmu
}

fn write_zip(path: &Path, files: &[(String, Vec<u8>)]) {
    let mut zip = zip::ZipWriter::new(File::create(path).unwrap());
    let options =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in files {
        zip.start_file(name.as_str(), options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

fn build_trivial() -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/trivial");
    let dir = trivial_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let so = dir.join("Trivial.so");
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&compiler)
        .args(["-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror"])
        .arg("-fvisibility=hidden")
        .arg("-o")
        .arg(&so)
        .arg(src.join("trivial.c"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler {compiler:?}: {e}"));
    assert!(
        out.status.success(),
        "compiling tests/trivial/trivial.c failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let fmu = dir.join("Trivial.fmu");
    write_zip(
        &fmu,
        &[
            (
                "modelDescription.xml".into(),
                trivial_description().into_bytes(),
            ),
            (
                "binaries/linux64/Trivial.so".into(),
                std::fs::read(&so).unwrap(),
            ),
        ],
    );
    fmu
}

/// Every Real, Integer and Boolean output of an instance, as f64 bit
/// patterns, for bit-for-bit comparisons.
pub fn all_outputs(inst: &fmi_import::Instance) -> Vec<(String, u64)> {
    use fmi_import::ValueType;
    let md = inst.description();
    md.output_variables()
        .map(|v| {
            let value = match v.value_type {
                ValueType::Real => inst.get_real(&[v.value_reference]).unwrap()[0].to_bits(),
                ValueType::Integer | ValueType::Enumeration => {
                    inst.get_integer(&[v.value_reference]).unwrap()[0] as u64
                }
                ValueType::Boolean => inst.get_boolean(&[v.value_reference]).unwrap()[0] as u64,
                ValueType::String => 0,
            };
            (v.name.clone(), value)
        })
        .collect()
}
