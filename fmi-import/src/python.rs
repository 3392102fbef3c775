//! Finding the Python runtime that FMUs built with pythonfmu need.
//!
//! Such an FMU's binary calls the CPython C API but does not link
//! `libpython`, and the Python it starts looks for its standard library and
//! packages the way an embedded interpreter does. Both are resolved here by
//! asking the interpreter itself; nothing is changed until the caller asks.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{Error, Result};
use crate::library::preload_library_global;

/// What an embedding process needs to know about a Python installation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PythonRuntime {
    /// The interpreter that was asked.
    pub executable: PathBuf,
    /// `libpython3.X.so...` of that interpreter.
    pub shared_library: PathBuf,
    /// `sys.base_prefix`: the installation holding the standard library
    /// (for a venv, the Python it was created from). Suitable as `PYTHONHOME`.
    pub home: PathBuf,
    /// The interpreter's `site-packages` directories (for a venv, the venv's).
    pub site_packages: Vec<PathBuf>,
}

const QUERY: &str = r#"
import os, site, sys, sysconfig
v = sysconfig.get_config_var
print(v("Py_ENABLE_SHARED") or 0)
libdirs = [v("LIBDIR") or "", os.path.join(v("LIBDIR") or "", v("MULTIARCH") or ""), v("LIBPL") or ""]
print(os.pathsep.join(libdirs))
print(os.pathsep.join(n for n in (v("INSTSONAME"), v("LDLIBRARY")) if n))
print(sys.base_prefix)
print(os.pathsep.join(site.getsitepackages()))
"#;

impl PythonRuntime {
    /// Runs `python` once to read its configuration.
    pub fn query(python: impl AsRef<Path>) -> Result<PythonRuntime> {
        let python = python.as_ref();
        let err = |message: String| Error::Python {
            python: python.to_owned(),
            message,
        };
        let out = Command::new(python)
            .args(["-I", "-c", QUERY])
            .output()
            .map_err(|e| err(format!("cannot run it: {e}")))?;
        if !out.status.success() {
            return Err(err(format!(
                "it failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            )));
        }
        let text = String::from_utf8(out.stdout).map_err(|_| err("non-UTF-8 output".into()))?;
        let lines: Vec<&str> = text.lines().collect();
        let [shared, libdirs, names, home, site] = lines[..] else {
            return Err(err(format!("unexpected output {text:?}")));
        };
        if shared.trim() != "1" {
            return Err(err(
                "it is a static build (Py_ENABLE_SHARED=0) with no libpython to load; \
                 pythonfmu FMUs need a Python built with --enable-shared"
                    .into(),
            ));
        }
        let split = |s: &str| -> Vec<PathBuf> {
            std::env::split_paths(s)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        };
        let candidates: Vec<PathBuf> = split(libdirs)
            .iter()
            .flat_map(|dir| split(names).into_iter().map(move |name| dir.join(name)))
            .collect();
        let shared_library = candidates
            .iter()
            .find(|p| p.is_file())
            .cloned()
            .ok_or_else(|| err(format!("no shared libpython among {candidates:?}")))?;
        Ok(PythonRuntime {
            executable: python.to_owned(),
            shared_library,
            home: PathBuf::from(home),
            site_packages: split(site),
        })
    }

    /// Loads [`Self::shared_library`] globally ([`preload_library_global`]).
    pub fn preload(&self) -> Result<()> {
        preload_library_global(&self.shared_library)
    }

    /// The environment an embedded interpreter needs to behave like this
    /// one: `PYTHONHOME` (standard library) and `PYTHONPATH` (packages).
    /// Returned rather than applied, because changing the environment of a
    /// running multi-threaded process is the caller's decision.
    pub fn environment(&self) -> Vec<(&'static str, std::ffi::OsString)> {
        let path = std::env::join_paths(&self.site_packages).unwrap_or_default();
        vec![
            ("PYTHONHOME", self.home.clone().into_os_string()),
            ("PYTHONPATH", path),
        ]
    }
}

/// The shared `libpython` of the interpreter `python`, for
/// [`preload_library_global`]. Fails with a clear message for a static build.
pub fn python_shared_library(python: impl AsRef<Path>) -> Result<PathBuf> {
    Ok(PythonRuntime::query(python)?.shared_library)
}
