//! The FNV-1a hashes, the library's (`wheelbot::fnv`): the state checksum and the GUID.

pub use wheelbot::fnv::*;
