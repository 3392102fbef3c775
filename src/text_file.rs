//! Reading a text input that a user names: only a regular file, and only
//! up to a bound, so that a FIFO, a device (`/dev/zero`) or a file that
//! grows cannot block the reader or fill its memory.

use std::io::Read;
use std::path::Path;

/// The text of `path`, if it is a regular file of at most `max_bytes`
/// bytes in UTF-8. The error says why, without the path (callers name it).
pub fn read_regular(path: &Path, max_bytes: u64, what: &str) -> Result<String, String> {
    let mut open = std::fs::OpenOptions::new();
    open.read(true);
    #[cfg(unix)]
    {
        // Opening a FIFO for reading blocks until a writer comes, unless
        // non-blocking; a regular file reads the same either way.
        use std::os::unix::fs::OpenOptionsExt;
        open.custom_flags(libc::O_NONBLOCK);
    }
    let f = open.open(path).map_err(|e| e.to_string())?;
    let md = f.metadata().map_err(|e| e.to_string())?;
    if !md.is_file() {
        return Err(format!(
            "not a regular file (a FIFO, a device or a directory): {what} is read from a file"
        ));
    }
    let too_big = || format!("larger than {max_bytes} bytes, the most {what} may have");
    if md.len() > max_bytes {
        return Err(too_big());
    }
    // A file may grow while read (or report a wrong size, like /proc):
    // never read more than one byte past the bound.
    let mut buf = Vec::new();
    f.take(max_bytes + 1)
        .read_to_end(&mut buf)
        .map_err(|e| e.to_string())?;
    if buf.len() as u64 > max_bytes {
        return Err(too_big());
    }
    String::from_utf8(buf).map_err(|_| "not UTF-8 text".into())
}
