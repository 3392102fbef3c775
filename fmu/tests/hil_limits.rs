//! The FMU's `hil_node` and `hil_watchdog` (red team, issue 10): their
//! declared min and max are the host driver's one statement of each limit
//! (`wheelbot_hil::driver::{NODE_RANGE, WATCHDOG_RANGE}`, which `hil-run`
//! takes too: hil/tests/hil_run_cli.rs), fmi2SetReal/fmi2SetInteger take
//! exactly that range, and connecting takes every value of it. They were
//! [0, 255] (the driver refuses 0) and [0.001, 60] s (the driver takes
//! 0.0164 s to 536.9 s).

use wheel_pendulum::hil::{connect, HilSettings};
use wheel_pendulum::model::Model;
use wheel_pendulum::model_description::xml;
use wheel_pendulum::variables::{by_name, Range};
use wheelbot_hil::driver::{NODE_RANGE, WATCHDOG_RANGE};

/// `min` and `max` of the variable `name` in the model description.
fn declared(name: &str) -> (String, String) {
    let x = xml();
    let at = x
        .find(&format!("name=\"{name}\""))
        .unwrap_or_else(|| panic!("no {name}"));
    let rest = &x[at..];
    let elem = &rest[..rest.find("</ScalarVariable>").unwrap()];
    let attr = |a: &str| {
        let i = elem.find(&format!(" {a}=\"")).unwrap() + a.len() + 3;
        elem[i..i + elem[i..].find('"').unwrap()].to_string()
    };
    (attr("min"), attr("max"))
}

#[test]
fn declared_ranges_are_the_drivers() {
    let (lo, hi) = WATCHDOG_RANGE;
    assert_eq!(
        by_name("hil_watchdog").unwrap().range,
        Some(Range::Real(lo, hi))
    );
    let (min, max) = declared("hil_watchdog");
    assert_eq!(
        (min.parse::<f64>().unwrap(), max.parse::<f64>().unwrap()),
        (lo, hi)
    );
    let (lo, hi) = (i32::from(NODE_RANGE.0), i32::from(NODE_RANGE.1));
    assert_eq!(
        by_name("hil_node").unwrap().range,
        Some(Range::Integer(lo, hi))
    );
    assert_eq!(declared("hil_node"), (lo.to_string(), hi.to_string()));
}

#[test]
fn the_setters_take_exactly_the_declared_range() {
    let vr = |n: &str| by_name(n).unwrap().vr;
    let (lo, hi) = WATCHDOG_RANGE;
    for (w, ok) in [
        (lo, true),
        (hi, true),
        (lo * (1.0 - 1e-12), false),
        (hi * (1.0 + 1e-12), false),
    ] {
        let r = Model::new().set_reals(&[vr("hil_watchdog")], &[w]);
        assert_eq!(r.is_ok(), ok, "hil_watchdog = {w:?}: {r:?}");
    }
    let (lo, hi) = (i32::from(NODE_RANGE.0), i32::from(NODE_RANGE.1));
    for (n, ok) in [(lo, true), (hi, true), (lo - 1, false), (hi + 1, false)] {
        let r = Model::new().set_integers(&[vr("hil_node")], &[n]);
        assert_eq!(r.is_ok(), ok, "hil_node = {n}: {r:?}");
    }
}

#[test]
fn connecting_takes_every_declared_value() {
    // On an interface that does not exist: settings it takes get as far as
    // opening the bus (an error naming `hil_interface`); others are refused
    // before, naming the setting.
    let attempt = |node: i32, watchdog: f64| {
        let s = HilSettings {
            enabled: true,
            interface: "no-such-can9".into(),
            node,
            watchdog,
            can_log: String::new(),
        };
        connect(&s, wheelbot::sim::Config::default()).expect_err("there is no such interface")
    };
    let (wlo, whi) = WATCHDOG_RANGE;
    let (nlo, nhi) = (i32::from(NODE_RANGE.0), i32::from(NODE_RANGE.1));
    for (n, w) in [(nlo, wlo), (nhi, whi), (nlo, whi), (nhi, wlo)] {
        let e = attempt(n, w);
        assert!(e.contains("`hil_interface` no-such-can9"), "{n}, {w}: {e}");
    }
    for (n, w, says) in [
        (nlo - 1, 0.1, "`hil_node`"),
        (nhi + 1, 0.1, "`hil_node`"),
        (1, wlo * (1.0 - 1e-12), "`hil_watchdog`"),
        (1, whi * (1.0 + 1e-12), "`hil_watchdog`"),
    ] {
        let e = attempt(n, w);
        assert!(e.contains(says), "{n}, {w}: {e}");
    }
}
