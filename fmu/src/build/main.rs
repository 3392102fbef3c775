//! `cargo run --release -p fmu`: packs `target/fmu/WheelPendulum.fmu` from
//! the shared library cargo built next to this program.
//!
//! `-- --check` instead compares the checked-in
//! `modelDescription/modelDescription.xml` and the manual's variable table
//! `docs/src/variables.md` with the generated ones; `-- --update` rewrites
//! them.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use wheel_pendulum::model_description::{documentation_html, xml, MODEL_IDENTIFIER};
use wheel_pendulum::variables_page;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// modelDescription/modelDescription.xml in the source tree.
fn checked_in() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("modelDescription")
        .join("modelDescription.xml")
}

/// docs/src/variables.md in the source tree.
fn page() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("docs")
        .join("src")
        .join("variables.md")
}

/// The checked-in files generated from the variable table, and their
/// contents as generated now.
fn generated() -> [(PathBuf, String); 2] {
    [
        (checked_in(), xml().to_string()),
        (page(), variables_page::markdown()),
    ]
}

fn stale() -> Vec<PathBuf> {
    generated()
        .into_iter()
        .filter(|(p, text)| fs::read_to_string(p).ok().as_deref() != Some(text))
        .map(|(p, _)| p)
        .collect()
}

fn pack(so: &Path, fmu: &Path) -> Result<(), String> {
    let binary = fs::read(so).map_err(|e| format!("cannot read {}: {e}", so.display()))?;
    let file =
        fs::File::create(fmu).map_err(|e| format!("cannot create {}: {e}", fmu.display()))?;
    let mut z = ZipWriter::new(file);
    let opts = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
    let doc = documentation_html();
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), xml().as_bytes()),
        (format!("binaries/linux64/{MODEL_IDENTIFIER}.so"), &binary),
        ("documentation/index.html".into(), doc.as_bytes()),
    ];
    for (name, data) in entries {
        z.start_file(name.as_str(), opts)
            .and_then(|_| z.write_all(data).map_err(Into::into))
            .map_err(|e| format!("cannot write {name} into {}: {e}", fmu.display()))?;
    }
    z.finish()
        .map_err(|e| format!("cannot finish {}: {e}", fmu.display()))?;
    Ok(())
}

/// `cargo run` builds this program and the rlib it links, not the cdylib:
/// build that now, with the profile this program was built with, so the
/// FMU always carries a binary as fresh as the sources.
fn build_shared_library(profile_dir: &Path) -> Result<(), String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let profile = profile_dir
        .file_name()
        .and_then(|p| p.to_str())
        .ok_or("no profile directory")?;
    let target_dir = profile_dir.parent().ok_or("no target directory")?;
    let mut cmd = std::process::Command::new(cargo);
    cmd.args(["build", "-q", "-p", "fmu", "--lib", "--manifest-path"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", target_dir);
    match profile {
        "debug" => {}
        "release" => {
            cmd.arg("--release");
        }
        other => {
            cmd.args(["--profile", other]);
        }
    }
    let status = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("building the FMU's shared library failed".into());
    }
    Ok(())
}

fn run() -> Result<(), String> {
    let arg = std::env::args().nth(1);
    match arg.as_deref() {
        Some("--check") => {
            if let Some(p) = stale().first() {
                return Err(format!(
                    "{} differs from the one generated from the variable table; run `cargo run -p fmu -- --update`",
                    p.display()
                ));
            }
            for (p, _) in generated() {
                println!("{} is up to date", p.display());
            }
            return Ok(());
        }
        Some("--update") => {
            for (p, text) in generated() {
                fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
                println!("wrote {}", p.display());
            }
            return Ok(());
        }
        Some(a) => {
            return Err(format!(
                "unknown argument `{a}` (expected --check or --update)"
            ))
        }
        None => {}
    }
    // Cargo puts the cdylib of this package next to this executable
    // (target/<profile>/), and the FMU goes to target/fmu/.
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let dir = exe.parent().ok_or("executable has no directory")?;
    let so = dir.join("libwheel_pendulum.so");
    build_shared_library(dir)?;
    let target = dir.parent().ok_or("no target directory")?;
    let out_dir = target.join("fmu");
    fs::create_dir_all(&out_dir).map_err(|e| e.to_string())?;
    let fmu = out_dir.join(format!("{MODEL_IDENTIFIER}.fmu"));
    pack(&so, &fmu)?;
    for p in stale() {
        eprintln!(
            "warning: {} differs from the generated one; run `cargo run -p fmu -- --update`",
            p.display()
        );
    }
    println!("{}", fmu.display());
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fmu: {e}");
            ExitCode::FAILURE
        }
    }
}
