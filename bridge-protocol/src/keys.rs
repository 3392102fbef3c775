//! The bridge's key space under one prefix (default `wheelbot/<name>`).
//!
//! | key | kind | what |
//! |---|---|---|
//! | `<p>/step` | queryable | step by `h` or to `until`; reply: time, status, outputs |
//! | `<p>/in/<variable>` | subscriber | set an input (fire and forget; errors go to `<p>/error`) |
//! | `<p>/set` | queryable | set parameters or inputs, `{"name": value, ...}` |
//! | `<p>/get` | queryable | read variables, `["name", ...]` (empty: every output) |
//! | `<p>/init` | queryable | initialise now (start/stop time, tolerance); reply like a step's |
//! | `<p>/terminate` | queryable | fmi2Terminate (then only `reset`) |
//! | `<p>/reset` | queryable | fmi2Reset: back to the start values, before initialisation |
//! | `<p>/state/save` | queryable | save the FMU state; reply `{"id": n, "time": t, "run": token}` |
//! | `<p>/state/restore` | queryable | restore a saved state, `{"id": n, "run": token}` |
//! | `<p>/state/drop` | queryable | free a saved state, `{"id": n, "run": token}` |
//! | `<p>/state/list` | queryable | the saved states (in pages) and the store's cap |
//! | `<p>/claim` | queryable | become the one driver, `{"driver": id}`; reply with the claim's key |
//! | `<p>/release` | queryable | end a claim, `{"driver": id, "key": k}` |
//! | `<p>/@/driver/<id>` | liveliness token | declared by a driver while it drives |
//! | `<p>/describe` | queryable | variables, units, causality, the binary layout |
//! | `<p>/out` | publication | outputs after every step (JSON) |
//! | `<p>/out/bin` | publication | the same, compact binary (only while someone listens) |
//! | `<p>/error` | publication | errors of `in/<variable>` messages |
//! | `<p>/@/status` | queryable | admin: steps, time, overruns, step cost |
//! | `<p>` | liveliness token | present while the bridge serves |
//!
//! `@` chunks are verbatim in Zenoh 1.x: `wheelbot/**` does not match the
//! admin keys, so a tool that subscribes to everything sees no admin traffic.
//!
//! Queryables that change the instance (everything but `get`, `describe`,
//! `state/list` and `@/status`) answer only a query for their exact key: a
//! wildcard query such as `wheelbot/**` never steps or resets anything.

/// Whether `prefix` can be a key prefix of the bridge: a Zenoh key
/// expression of plain chunks (no wildcards, `$`, `?` or `#`, no empty or
/// `@` chunks).
pub fn check_prefix(prefix: &str) -> Result<(), String> {
    let bad = prefix.is_empty()
        || prefix.split('/').any(|c| {
            c.is_empty()
                || c.starts_with('@')
                || c.contains(['*', '$', '?', '#'])
                || c.chars().any(char::is_control)
        });
    if bad {
        return Err(format!(
            "`{prefix}` is not a key prefix: plain chunks separated by `/`, e.g. wheelbot/wheel              (no wildcards, `$`, `?`, `#`, empty or `@` chunks)"
        ));
    }
    Ok(())
}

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
    pub fn init(&self) -> String {
        self.k("init")
    }
    pub fn terminate(&self) -> String {
        self.k("terminate")
    }
    pub fn state_drop(&self) -> String {
        self.k("state/drop")
    }
    pub fn state_list(&self) -> String {
        self.k("state/list")
    }
    pub fn claim(&self) -> String {
        self.k("claim")
    }
    pub fn release(&self) -> String {
        self.k("release")
    }
    /// The liveliness token of driver `id`.
    pub fn driver(&self, id: &str) -> String {
        self.k(&format!("@/driver/{id}"))
    }
    /// Every driver token (for the bridge's liveliness subscriber).
    pub fn drivers(&self) -> String {
        self.k("@/driver/*")
    }
    /// The driver named by a token key.
    pub fn driver_id<'a>(&self, key: &'a str) -> Option<&'a str> {
        key.strip_prefix(&self.prefix)?.strip_prefix("/@/driver/")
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
    fn prefixes_are_plain_chunks() {
        assert!(check_prefix("wheelbot/wheel").is_ok());
        for bad in [
            "",
            "wheelbot/*",
            "wheelbot/**",
            "a//b",
            "a/@/b",
            "a/$x",
            "a?b",
            "/a",
        ] {
            assert!(check_prefix(bad).is_err(), "{bad}");
        }
    }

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
        assert_eq!(k.driver("p1"), "wheelbot/w1/@/driver/p1");
        assert_eq!(k.driver_id("wheelbot/w1/@/driver/p1"), Some("p1"));
    }
}
