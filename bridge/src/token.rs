//! Random tokens: the run of a bridge process (in every reference to a
//! saved state) and the key of a claim (which `release` needs).

use std::hash::{BuildHasher, Hasher};

/// 128 bits as 32 hex digits, from the standard library's per-process
/// random hash keys (a fresh `RandomState` each time), the clock and the
/// process id. Unique by accident, not a secret against an eavesdropper:
/// it guards against mistakes (a reference kept across a restart, a tool
/// releasing another's claim), as the driver claim itself does.
pub fn random_token() -> String {
    let word = |salt: u64| {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u64(salt);
        h.write_u32(std::process::id());
        if let Ok(d) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            h.write_u128(d.as_nanos());
        }
        h.finish()
    };
    format!("{:016x}{:016x}", word(1), word(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_32_hex_digits_and_differ() {
        let (a, b) = (random_token(), random_token());
        assert_eq!(a.len(), 32);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }
}
