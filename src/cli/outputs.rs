//! Output paths checked before the work that fills them: a command that
//! writes several files (a sweep's CSV and plot, `optimize`'s out-dir)
//! either writes them all or, when one path is unusable, none, instead of
//! failing half-way after minutes of runs.
//!
//! A directory is made only when the command is asked for one
//! (`optimize --out-dir`, [`make_out_dir`]), and then said; a file whose
//! directory does not exist is refused, as `cp` and a shell's `>` refuse
//! it, rather than the directory made silently.

use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

/// Checks that each `(argument, path)` can be written, before anything
/// is: no two are the same file (see [`check_distinct`]), a missing
/// parent directory, a directory or a path under a regular file is
/// refused, an existing file is opened for writing without truncating it,
/// and a new one is created and removed again. Nothing is left behind.
/// The error names the argument and the path.
pub fn check_writable(paths: &[(&str, &Path)]) -> Result<(), String> {
    check_distinct(paths)?;
    paths
        .iter()
        .try_for_each(|&(arg, p)| probe(p).map_err(|e| format!("{arg} {}: {e}", p.display())))
}

/// Makes the directory `dir` that the command was asked to write into
/// (`arg`, e.g. `--out-dir`), with its missing parents, and says so; the
/// [`Made`] removes them again if the work fails before writing there.
pub fn make_out_dir(arg: &str, dir: &Path) -> Result<Made, String> {
    let mut made = Made(Vec::new());
    match std::fs::metadata(dir) {
        Ok(md) if md.is_dir() => return Ok(made),
        Ok(_) => return Err(format!("{arg} {}: not a directory", dir.display())),
        Err(_) => {}
    }
    if let Err(e) = create_dirs(dir, &mut made.0) {
        made.undo();
        return Err(format!("{arg} {}: {e}", dir.display()));
    }
    super::report::made_dir(dir);
    Ok(made)
}

/// The directories [`make_out_dir`] made, to remove again if the work
/// fails before writing into them.
#[derive(Debug)]
#[must_use]
pub struct Made(Vec<PathBuf>);

impl Made {
    /// Removes the directories made, innermost first; `remove_dir` only
    /// removes an empty directory, so nothing written there since goes.
    pub fn undo(self) {
        for d in self.0.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// Refuses two outputs of one command that are one file: the later write
/// would silently replace the earlier. Paths are compared where they
/// point: an existing file by its canonical path (and, on Unix, its device
/// and inode: a hard link is the same file), a new one by its existing
/// parent's canonical path and its name, else as given (made absolute).
/// An existing file that is not a regular one (`/dev/null`) may take
/// several outputs.
pub fn check_distinct(paths: &[(&str, &Path)]) -> Result<(), String> {
    let ids: Vec<Option<Identity>> = paths.iter().map(|(_, p)| identity(p)).collect();
    for (i, a) in ids.iter().enumerate() {
        let Some(a) = a else { continue };
        if let Some(j) = ids[..i].iter().position(|b| b.as_ref() == Some(a)) {
            let ((na, pa), (nb, pb)) = (paths[j], paths[i]);
            return Err(format!(
                "{na} {} and {nb} {} are the same file: give each output its own path",
                pa.display(),
                pb.display()
            ));
        }
    }
    Ok(())
}

/// `a` and `b` name one file: the same path as given, or the same file
/// where they point (as [`check_distinct`] compares them).
pub fn same_file(a: &Path, b: &Path) -> bool {
    a == b || identity(a).is_some_and(|x| identity(b).as_ref() == Some(&x))
}

/// What [`check_distinct`] compares: the resolved path, or an existing
/// file's device and inode.
#[derive(Debug, PartialEq)]
enum Identity {
    Path(PathBuf),
    #[cfg(unix)]
    Inode(u64, u64),
}

/// `None`: an existing non-regular file, not compared.
fn identity(p: &Path) -> Option<Identity> {
    if let Ok(md) = std::fs::metadata(p) {
        if !md.is_file() {
            return None;
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            return Some(Identity::Inode(md.dev(), md.ino()));
        }
    }
    if let Ok(c) = std::fs::canonicalize(p) {
        return Some(Identity::Path(c));
    }
    if let (Some(dir), Some(name)) = (p.parent(), p.file_name()) {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(c) = std::fs::canonicalize(dir) {
            return Some(Identity::Path(c.join(name)));
        }
    }
    Some(Identity::Path(
        std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()),
    ))
}

fn probe(p: &Path) -> Result<(), String> {
    if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
        match std::fs::metadata(dir) {
            Ok(md) if md.is_dir() => {}
            Ok(_) => return Err(format!("{} is not a directory", dir.display())),
            Err(_) => {
                return Err(format!(
                    "the directory {} does not exist (make it first: mkdir -p {})",
                    dir.display(),
                    dir.display()
                ))
            }
        }
    }
    match std::fs::metadata(p) {
        Ok(md) if md.is_dir() => Err("is a directory".into()),
        Ok(_) => {
            // Non-blocking, so that a FIFO without a reader is an error
            // (ENXIO) here rather than a hang; no truncation: the file is
            // only replaced once the work is done.
            let mut o = OpenOptions::new();
            o.write(true);
            #[cfg(unix)]
            {
                use std::os::unix::fs::OpenOptionsExt;
                o.custom_flags(libc::O_NONBLOCK);
            }
            o.open(p).map(drop).map_err(|e| e.to_string())
        }
        Err(_) => {
            OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(p)
                .map_err(|e| e.to_string())?;
            std::fs::remove_file(p).map_err(|e| e.to_string())
        }
    }
}

/// `create_dir_all`, recording each directory it makes.
fn create_dirs(dir: &Path, made: &mut Vec<PathBuf>) -> Result<(), String> {
    if dir.is_dir() {
        return Ok(());
    }
    if let Some(up) = dir.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dirs(up, made)?;
    }
    match std::fs::create_dir(dir) {
        Ok(()) => {
            made.push(dir.to_path_buf());
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => Ok(()),
        Err(e) => Err(format!("directory {}: {e}", dir.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_leaves_nothing_and_names_the_path() {
        let d = std::env::temp_dir().join(format!("wb-outputs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("taken")).unwrap();
        let ok = d.join("a.csv");
        let bad = d.join("taken");
        let e = check_writable(&[("--out", &ok), ("--plot", &bad)]).unwrap_err();
        assert!(
            e.contains("--plot") && e.contains(&bad.display().to_string()),
            "{e}"
        );
        assert!(!ok.exists());
        // An existing file is kept as it is.
        check_writable(&[("--out", &ok)]).unwrap();
        std::fs::write(&ok, "keep").unwrap();
        check_writable(&[("--out", &ok)]).unwrap();
        assert_eq!(std::fs::read_to_string(&ok).unwrap(), "keep");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Issue 17: a missing directory was made silently (`--out a/b/c.csv`
    /// left a/b behind); now it is refused, naming it, and nothing is made.
    #[test]
    fn a_missing_directory_is_refused_not_made() {
        let d = std::env::temp_dir().join(format!("wb-outputs-dir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let deep = d.join("new").join("deeper").join("a.csv");
        let e = check_writable(&[("--out", &deep)]).unwrap_err();
        assert!(e.contains("does not exist") && e.contains("deeper"), "{e}");
        assert!(!d.join("new").exists(), "no directory made");
        // Asked for (`--out-dir`): made, and undone on a failure.
        let out = d.join("new").join("deeper");
        let made = make_out_dir("--out-dir", &out).unwrap();
        assert!(out.is_dir());
        made.undo();
        assert!(!d.join("new").exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
