//! The git commit that `wheelbot --version` prints, read at build time.
//!
//! Only with the `cli-extras` feature (the binary's default build): the
//! FMU and the HIL crates build this package without it, so a new commit
//! does not rebuild them. Outside a git checkout (a source archive) the
//! commit is "unknown".

use std::path::Path;
use std::process::Command;

fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let o = Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_CLI_EXTRAS").is_none() {
        return;
    }
    let dir =
        std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let commit = git(&dir, &["rev-parse", "--short=12", "HEAD"]);
    println!(
        "cargo:rustc-env=WHEELBOT_VERSION={} (commit {})",
        std::env::var("CARGO_PKG_VERSION").unwrap_or_default(),
        commit.as_deref().unwrap_or("unknown")
    );
    // Run again when HEAD moves: HEAD itself (a checkout) and the branch
    // it points to (a commit), loose or packed.
    let path = |p: String| {
        let p = Path::new(&p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            dir.join(p)
        }
    };
    // (Only files that exist: a missing one would rerun it every build.)
    let mut watch = Vec::new();
    if let Some(g) = git(&dir, &["rev-parse", "--git-dir"]).map(path) {
        watch.push(g.join("HEAD"));
    }
    if let (Some(common), Some(branch)) = (
        git(&dir, &["rev-parse", "--git-common-dir"]).map(path),
        git(&dir, &["symbolic-ref", "-q", "HEAD"]),
    ) {
        watch.push(common.join(branch));
        watch.push(common.join("packed-refs"));
    }
    for f in watch.iter().filter(|f| f.is_file()) {
        println!("cargo:rerun-if-changed={}", f.display());
    }
}
