//! Unpacking an `.fmu` (a zip archive) into a private temporary directory.
//!
//! The FMU's shared library has to be a real file for `dlopen`, and its
//! `resources/` folder has to be a real directory because the FMU reads it
//! through a `file://` URI, so the whole archive is extracted.

use std::fs::File;
use std::path::{Path, PathBuf};

use tempfile::TempDir;

use crate::error::{Error, Result};

/// An extracted FMU; the directory is deleted when this is dropped.
#[derive(Debug)]
pub(crate) struct Unpacked {
    dir: TempDir,
}

impl Unpacked {
    pub(crate) fn extract(fmu: &Path) -> Result<Unpacked> {
        let file = File::open(fmu).map_err(|source| Error::Io {
            action: "cannot open FMU",
            path: fmu.to_owned(),
            source,
        })?;
        let archive_err = |source| Error::Archive {
            path: fmu.to_owned(),
            source,
        };
        let mut zip = zip::ZipArchive::new(file).map_err(archive_err)?;
        let dir = tempfile::Builder::new()
            .prefix("fmi-import-")
            .tempdir()
            .map_err(|source| Error::Io {
                action: "cannot create a temporary directory for",
                path: fmu.to_owned(),
                source,
            })?;
        // `extract` refuses entries that would land outside `dir` ("zip slip").
        zip.extract(dir.path()).map_err(archive_err)?;
        Ok(Unpacked { dir })
    }

    pub(crate) fn root(&self) -> &Path {
        self.dir.path()
    }

    pub(crate) fn read_model_description(&self) -> Result<String> {
        let path = self.root().join("modelDescription.xml");
        std::fs::read_to_string(&path).map_err(|source| Error::Io {
            action: "cannot read",
            path,
            source,
        })
    }

    /// `binaries/linux64/<modelIdentifier>.so`, the only platform we run on.
    pub(crate) fn binary(&self, model_identifier: &str) -> PathBuf {
        self.root()
            .join("binaries")
            .join("linux64")
            .join(format!("{model_identifier}.so"))
    }

    /// The `fmuResourceLocation` argument of fmi2Instantiate.
    pub(crate) fn resource_uri(&self) -> String {
        file_uri(&self.root().join("resources"))
    }
}

/// `file:///abs/path` with everything except unreserved characters and `/`
/// percent-encoded, as RFC 3986 (and the FMI standard) require.
pub(crate) fn file_uri(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let mut uri = String::from("file://");
    for &b in path.as_os_str().as_bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uri_encodes_reserved_bytes() {
        assert_eq!(
            file_uri(Path::new("/tmp/a b/ü%/x")),
            "file:///tmp/a%20b/%C3%BC%25/x"
        );
    }
}
