//! The saved FMU states a bridge holds (`state/save`, `state/restore`,
//! `state/drop`, `state/list`): serialized bytes under ids, within a cap
//! on their number and their bytes, and the token of this bridge run that
//! every reference to them carries.

use crate::protocol::{StateInfo, StateList, STATE_LIST_PAGE};
use crate::served::{Failure, Res};
use crate::token::random_token;
use std::collections::BTreeMap;

/// Bounds of the bridge's state store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Saved states held at most; `state/save` beyond it is refused.
    pub max_states: usize,
    /// Bytes of saved states held at most.
    pub max_state_bytes: usize,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_states: 1000,
            max_state_bytes: 256 << 20,
        }
    }
}

/// One saved state: the FMU's bytes and where the run was.
#[derive(Debug, Clone)]
pub struct Saved {
    pub time: f64,
    /// The FMU had said the simulation is over (fmi2Terminated).
    pub terminated: bool,
    /// The last step had ended early with fmi2Discard (StepFailed).
    pub step_failed: bool,
    /// fmi2Terminate had been called.
    pub ended: bool,
    pub bytes: Vec<u8>,
}

pub struct StateStore {
    states: BTreeMap<u64, Saved>,
    bytes: usize,
    next: u64,
    limits: Limits,
    run: String,
}

impl StateStore {
    pub fn new(limits: Limits) -> StateStore {
        StateStore {
            states: BTreeMap::new(),
            bytes: 0,
            next: 1,
            limits,
            // Ids start at 1 in every run: the token tells a reference kept
            // across a restart from a current one.
            run: random_token(),
        }
    }

    pub fn run(&self) -> &str {
        &self.run
    }

    pub fn len(&self) -> usize {
        self.states.len()
    }

    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    fn full(&self, more_bytes: usize) -> Failure {
        let l = self.limits;
        Failure::new(format!(
            "the state store is full ({} states, {} bytes{}; the cap is {} states or {} bytes): \
             free states with `state/drop`",
            self.states.len(),
            self.bytes,
            if more_bytes > 0 {
                format!(", and this state is {more_bytes} more")
            } else {
                String::new()
            },
            l.max_states,
            l.max_state_bytes
        ))
    }

    /// Refuses a save when the store holds as many states as it may (so
    /// that the FMU is not asked to serialise a state in vain).
    pub fn check_room(&self) -> Res<()> {
        if self.states.len() >= self.limits.max_states {
            return Err(self.full(0));
        }
        Ok(())
    }

    /// Keeps `saved` under a new id, unless its bytes would take the store
    /// beyond its cap: checked before it is added, so the cap holds.
    pub fn insert(&mut self, saved: Saved) -> Res<u64> {
        self.check_room()?;
        let n = saved.bytes.len();
        if self.bytes + n > self.limits.max_state_bytes {
            return Err(self.full(n));
        }
        let id = self.next;
        self.next += 1;
        self.bytes += n;
        self.states.insert(id, saved);
        Ok(id)
    }

    /// The state `id`, if `run` (when given) is this bridge's run.
    pub fn get(&self, id: u64, run: Option<&str>) -> Res<&Saved> {
        self.check_run(id, run)?;
        self.states
            .get(&id)
            .ok_or_else(|| Failure::new(format!("no saved state with id {id}")))
    }

    fn check_run(&self, id: u64, run: Option<&str>) -> Res<()> {
        match run {
            Some(r) if r != self.run => Err(Failure::new(format!(
                "state {id} was saved by another run of the bridge (run {r}; this is run {}): \
                 saved states live only as long as the bridge process that holds them",
                self.run
            ))),
            _ => Ok(()),
        }
    }

    pub fn remove(&mut self, id: u64, run: Option<&str>) -> Res<()> {
        self.check_run(id, run)?;
        let saved = self
            .states
            .remove(&id)
            .ok_or_else(|| Failure::new(format!("no saved state with id {id}")))?;
        self.bytes -= saved.bytes.len();
        Ok(())
    }

    /// One page of `state/list`: the states after `after`, at most
    /// [`STATE_LIST_PAGE`].
    pub fn list(&self, after: Option<u64>) -> StateList {
        let from = after.map_or(0, |a| a.saturating_add(1));
        let mut states: Vec<StateInfo> = self
            .states
            .range(from..)
            .take(STATE_LIST_PAGE + 1)
            .map(|(&id, s)| StateInfo {
                id,
                time: s.time,
                bytes: s.bytes.len(),
            })
            .collect();
        let next = if states.len() > STATE_LIST_PAGE {
            states.truncate(STATE_LIST_PAGE);
            states.last().map(|s| s.id)
        } else {
            None
        };
        StateList {
            states,
            count: self.states.len(),
            next,
            bytes: self.bytes,
            max_states: self.limits.max_states,
            max_bytes: self.limits.max_state_bytes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn saved(n: usize) -> Saved {
        Saved {
            time: 0.0,
            terminated: false,
            step_failed: false,
            ended: false,
            bytes: vec![0; n],
        }
    }

    #[test]
    fn the_byte_cap_is_checked_before_a_state_is_added() {
        let mut s = StateStore::new(Limits {
            max_states: 100,
            max_state_bytes: 250,
        });
        s.insert(saved(100)).unwrap();
        s.insert(saved(100)).unwrap();
        let e = s.insert(saved(100)).unwrap_err().message;
        assert!(e.contains("full") && e.contains("100 more"), "{e}");
        assert_eq!(s.list(None).bytes, 200);
        s.insert(saved(50)).unwrap();
        assert_eq!(s.list(None).bytes, 250);
    }

    #[test]
    fn lists_come_in_pages() {
        let mut s = StateStore::new(Limits {
            max_states: 3000,
            max_state_bytes: 1 << 20,
        });
        for _ in 0..(STATE_LIST_PAGE + 5) {
            s.insert(saved(1)).unwrap();
        }
        let first = s.list(None);
        assert_eq!(first.states.len(), STATE_LIST_PAGE);
        assert_eq!(first.count, STATE_LIST_PAGE + 5);
        let second = s.list(first.next);
        assert_eq!(second.states.len(), 5);
        assert_eq!(second.next, None);
        assert_eq!(second.states[0].id, first.states.last().unwrap().id + 1);
    }

    #[test]
    fn references_from_another_run_are_refused() {
        let mut s = StateStore::new(Limits::default());
        let id = s.insert(saved(1)).unwrap();
        let run = s.run().to_string();
        assert!(s.get(id, Some(&run)).is_ok());
        assert!(s.get(id, None).is_ok());
        let e = s.get(id, Some("0123")).unwrap_err().message;
        assert!(e.contains("another run of the bridge"), "{e}");
        assert_ne!(StateStore::new(Limits::default()).run(), run);
        assert_eq!(run.len(), 32);
    }
}
