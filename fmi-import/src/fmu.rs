//! [`Fmu`]: an opened `.fmu` — its description and loaded binary — from
//! which any number of [`Instance`]s can be created.

use std::ffi::CString;
use std::path::Path;
use std::sync::{Arc, Mutex};

use crate::archive::Unpacked;
use crate::description::ModelDescription;
use crate::error::{Error, Result};
use crate::instance::Instance;
use crate::library::FmuLibrary;
use crate::logger::{LogRecord, Sink};

/// An opened FMU. Cheap to clone (shared), `Send + Sync`: instances may be
/// created and run on any threads. Instances keep the FMU alive, so the
/// binary stays loaded and the unpacked directory stays on disk for as long
/// as any instance exists.
#[derive(Clone)]
pub struct Fmu {
    pub(crate) inner: Arc<FmuInner>,
}

/// Fields drop in declaration order: the library is unloaded before the
/// directory holding it is deleted.
pub(crate) struct FmuInner {
    pub(crate) description: ModelDescription,
    pub(crate) library: FmuLibrary,
    pub(crate) resource_uri: CString,
    pub(crate) guid: CString,
    pub(crate) unpacked: Unpacked,
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu")
            .field("model_name", &self.inner.description.model_name)
            .field("library", &self.inner.library.path)
            .finish()
    }
}

impl Fmu {
    /// Unpacks `path` into a temporary directory, parses its
    /// `modelDescription.xml` and loads `binaries/linux64/<modelIdentifier>.so`
    /// with all FMI 2.0 Co-Simulation functions.
    ///
    /// FMUs that embed Python (pythonfmu) need libpython loaded first; see
    /// the crate documentation.
    pub fn open(path: impl AsRef<Path>) -> Result<Fmu> {
        let unpacked = Unpacked::extract(path.as_ref())?;
        let description = ModelDescription::parse(&unpacked.read_model_description()?)?;
        if !description.fmi_version.starts_with("2.") {
            return Err(Error::Unsupported(format!(
                "fmiVersion {:?}, only FMI 2.0 is supported",
                description.fmi_version
            )));
        }
        let id = &description.co_simulation.model_identifier;
        // It names a file inside the archive: no path separators, no "..".
        if id.is_empty() || id.contains(['/', '\\', '\0']) || id == "." || id == ".." {
            return Err(Error::ModelDescription(format!(
                "modelIdentifier {id:?} is not a valid file name"
            )));
        }
        let library = FmuLibrary::load(&unpacked.binary(id))?;
        let resource_uri =
            CString::new(unpacked.resource_uri()).map_err(|_| Error::NulInString {
                function: "fmi2Instantiate",
            })?;
        let guid = CString::new(description.guid.clone())
            .map_err(|_| Error::ModelDescription("guid contains a NUL byte".into()))?;
        Ok(Fmu {
            inner: Arc::new(FmuInner {
                description,
                library,
                resource_uri,
                guid,
                unpacked,
            }),
        })
    }

    pub fn description(&self) -> &ModelDescription {
        &self.inner.description
    }

    /// Where the archive was unpacked (deleted when the last user is dropped).
    pub fn unpacked_dir(&self) -> &Path {
        self.inner.unpacked.root()
    }

    /// The loaded binary, `<unpacked_dir>/binaries/linux64/<id>.so`.
    pub fn library_path(&self) -> &Path {
        &self.inner.library.path
    }

    /// Creates a Co-Simulation instance whose log messages are buffered;
    /// collect them with [`Instance::take_log`].
    pub fn instantiate(&self, name: &str, visible: bool, logging_on: bool) -> Result<Instance> {
        Instance::new(
            self.inner.clone(),
            name,
            visible,
            logging_on,
            Sink::Buffer(Mutex::new(Vec::new())),
        )
    }

    /// Like [`Fmu::instantiate`], but every log message is passed to
    /// `logger` as soon as the FMU emits it (on the thread that called into
    /// the FMU). Nothing is buffered.
    pub fn instantiate_with_logger(
        &self,
        name: &str,
        visible: bool,
        logging_on: bool,
        logger: impl Fn(LogRecord) + Send + Sync + 'static,
    ) -> Result<Instance> {
        Instance::new(
            self.inner.clone(),
            name,
            visible,
            logging_on,
            Sink::Callback(Box::new(logger)),
        )
    }
}
