//! The bridge's key space under one prefix (default `wheelbot/<name>`).
//!
//! | key | kind | what |
//! |---|---|---|
//! | `<p>/step` | queryable | step by `h` or to `until`; reply: time, status, outputs |
//! | `<p>/in/<variable>` | subscriber | set an input (fire and forget; errors go to `<p>/error`) |
//! | `<p>/set` | queryable | set parameters or inputs, `{"name": value, ...}` |
//! | `<p>/get` | queryable | read variables, `["name", ...]` (empty: every output) |
//! | `<p>/reset` | queryable | fmi2Reset: back to the start values, before initialisation |
//! | `<p>/state/save` | queryable | save the FMU state; reply `{"id": n, "time": t}` |
//! | `<p>/state/restore` | queryable | restore a saved state, `{"id": n}` |
//! | `<p>/describe` | queryable | variables, units, causality, the binary layout |
//! | `<p>/out` | publication | outputs after every step (JSON) |
//! | `<p>/out/bin` | publication | the same, compact binary (only while someone listens) |
//! | `<p>/error` | publication | errors of `in/<variable>` messages |
//! | `<p>/@/status` | queryable | admin: steps, time, overruns, step cost |
//! | `<p>` | liveliness token | present while the bridge serves |
//!
//! `@` chunks are verbatim in Zenoh 1.x: `wheelbot/**` does not match the
//! admin keys, so a tool that subscribes to everything sees no admin traffic.

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    pub prefix: String,
}

impl Keys {
    pub fn new(prefix: impl Into<String>) -> Keys {
        Keys {
            prefix: prefix.into().trim_end_matches('/').to_string(),
        }
    }

    fn k(&self, tail: &str) -> String {
        format!("{}/{tail}", self.prefix)
    }

    pub fn step(&self) -> String {
        self.k("step")
    }
    pub fn input(&self, variable: &str) -> String {
        self.k(&format!("in/{variable}"))
    }
    pub fn inputs(&self) -> String {
        self.k("in/*")
    }
    pub fn set(&self) -> String {
        self.k("set")
    }
    pub fn get(&self) -> String {
        self.k("get")
    }
    pub fn reset(&self) -> String {
        self.k("reset")
    }
    pub fn state_save(&self) -> String {
        self.k("state/save")
    }
    pub fn state_restore(&self) -> String {
        self.k("state/restore")
    }
    pub fn describe(&self) -> String {
        self.k("describe")
    }
    pub fn out(&self) -> String {
        self.k("out")
    }
    pub fn out_bin(&self) -> String {
        self.k("out/bin")
    }
    pub fn error(&self) -> String {
        self.k("error")
    }
    pub fn status(&self) -> String {
        self.k("@/status")
    }
    pub fn liveliness(&self) -> String {
        self.prefix.clone()
    }
    /// The variable named by an `in/<variable>` key.
    pub fn input_name<'a>(&self, key: &'a str) -> Option<&'a str> {
        key.strip_prefix(&self.prefix)?.strip_prefix("/in/")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_under_the_prefix() {
        let k = Keys::new("wheelbot/w1/");
        assert_eq!(k.step(), "wheelbot/w1/step");
        assert_eq!(k.status(), "wheelbot/w1/@/status");
        assert_eq!(
            k.input_name("wheelbot/w1/in/psi_dot_ref"),
            Some("psi_dot_ref")
        );
        assert_eq!(k.input_name("wheelbot/w2/in/psi_dot_ref"), None);
    }
}
