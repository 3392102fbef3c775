//! The live instances and FMU states this library handed out.
//!
//! A master may pass any pointer back: a freed instance, a state of another
//! FMU, garbage. Dereferencing such a pointer is undefined behaviour, so
//! every pointer is first looked up here; only addresses we allocated and
//! have not yet freed are ever dereferenced. (A lookup is one uncontended
//! read lock, a few nanoseconds next to a step's hundreds.)

use std::collections::HashSet;
use std::sync::{PoisonError, RwLock};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    Instance,
    State,
}

static LIVE: RwLock<Option<HashSet<(Kind, usize)>>> = RwLock::new(None);

pub fn insert(kind: Kind, addr: usize) {
    let mut g = LIVE.write().unwrap_or_else(PoisonError::into_inner);
    g.get_or_insert_with(HashSet::new).insert((kind, addr));
}

/// Removes `addr`; false if it was not live.
pub fn remove(kind: Kind, addr: usize) -> bool {
    let mut g = LIVE.write().unwrap_or_else(PoisonError::into_inner);
    g.as_mut().is_some_and(|s| s.remove(&(kind, addr)))
}

pub fn contains(kind: Kind, addr: usize) -> bool {
    let g = LIVE.read().unwrap_or_else(PoisonError::into_inner);
    g.as_ref().is_some_and(|s| s.contains(&(kind, addr)))
}
