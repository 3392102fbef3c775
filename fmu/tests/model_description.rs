//! The checked-in modelDescription.xml is the generated one, and the
//! generated one says what the FMI 2.0 standard and the manual (docs/src/variables.md) require.

use quick_xml::events::Event;
use quick_xml::{Reader, XmlVersion};
use std::collections::HashMap;
use wheel_pendulum::model_description::{guid, xml};
use wheel_pendulum::variables::{Causality, VARIABLES};

#[test]
fn checked_in_model_description_is_the_generated_one() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../modelDescription/modelDescription.xml"
    );
    let on_disk = std::fs::read_to_string(path).expect("modelDescription/modelDescription.xml");
    assert!(
        on_disk == xml(),
        "modelDescription/modelDescription.xml is stale: run `cargo run -p fmu -- --update`"
    );
}

/// Every element as (name, attributes), in document order.
fn elements() -> Vec<(String, HashMap<String, String>)> {
    let mut r = Reader::from_str(xml());
    let mut out = Vec::new();
    loop {
        match r.read_event().expect("well-formed XML") {
            Event::Start(e) | Event::Empty(e) => {
                let name = e.name().into_inner().to_string();
                let attrs = e
                    .attributes()
                    .map(|a| {
                        let a = a.unwrap();
                        (
                            a.key.into_inner().to_string(),
                            a.normalized_value(XmlVersion::Explicit1_0)
                                .unwrap()
                                .into_owned(),
                        )
                    })
                    .collect();
                out.push((name, attrs));
            }
            Event::Eof => break,
            _ => {}
        }
    }
    out
}

#[test]
fn capabilities_experiment_and_guid() {
    let els = elements();
    let get = |n: &str| {
        &els.iter()
            .find(|(e, _)| e == n)
            .unwrap_or_else(|| panic!("no {n}"))
            .1
    };
    let root = get("fmiModelDescription");
    assert_eq!(root["fmiVersion"], "2.0");
    assert_eq!(root["guid"], guid());
    let cs = get("CoSimulation");
    assert_eq!(cs["modelIdentifier"], "WheelPendulum");
    for cap in [
        "canHandleVariableCommunicationStepSize",
        "canGetAndSetFMUstate",
        "canSerializeFMUstate",
        "canNotUseMemoryManagementFunctions",
    ] {
        assert_eq!(cs[cap], "true", "{cap}");
    }
    let de = get("DefaultExperiment");
    assert_eq!(de["startTime"].parse::<f64>().unwrap(), 0.0);
    // The full contact model's repeated jumps are shown to 8 s.
    assert_eq!(de["stopTime"].parse::<f64>().unwrap(), 8.0);
    assert_eq!(de["stepSize"].parse::<f64>().unwrap(), 1e-3);
    let cats: Vec<&str> = els
        .iter()
        .filter(|(e, _)| e == "Category")
        .map(|(_, a)| a["name"].as_str())
        .collect();
    for c in ["logEvents", "logStatusWarning", "logStatusError", "logAll"] {
        assert!(cats.contains(&c), "log category {c}");
    }
}

#[test]
fn variables_units_and_structure() {
    let els = elements();
    let units: Vec<&str> = els
        .iter()
        .filter(|(e, _)| e == "Unit")
        .map(|(_, a)| a["name"].as_str())
        .collect();
    // ScalarVariable followed by its type element.
    let mut vars = Vec::new();
    for w in els.windows(2) {
        if w[0].0 == "ScalarVariable" {
            vars.push((&w[0].1, &w[1].0, &w[1].1));
        }
    }
    assert_eq!(vars.len(), VARIABLES.len());
    for (i, (sv, ty, t)) in vars.iter().enumerate() {
        assert_eq!(sv["name"], VARIABLES[i].name);
        assert_eq!(sv["valueReference"], VARIABLES[i].vr.to_string());
        assert!(
            sv.contains_key("variability"),
            "{}: explicit variability",
            sv["name"]
        );
        if let Some(u) = t.get("unit") {
            assert!(
                units.contains(&u.as_str()),
                "{}: unit {u} not defined",
                sv["name"]
            );
        } else {
            assert_ne!(ty.as_str(), "Real", "{}: a Real without unit", sv["name"]);
        }
        // Outputs are calculated (no start); parameters and inputs carry one.
        assert_eq!(
            t.contains_key("start"),
            sv["causality"] != "output",
            "{}",
            sv["name"]
        );
    }
    let expected: Vec<String> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| (i + 1).to_string())
        .collect();
    let unknowns: Vec<&str> = els
        .iter()
        .filter(|(e, _)| e == "Unknown")
        .map(|(_, a)| a["index"].as_str())
        .collect();
    // Listed once under Outputs and once under InitialUnknowns.
    assert_eq!(unknowns.len(), 2 * expected.len());
    assert_eq!(unknowns[..expected.len()], unknowns[expected.len()..]);
    assert!(unknowns[..expected.len()].iter().eq(expected.iter()));
    for n in [
        "x",
        "y",
        "lambda_2",
        "liftoff_time",
        "landing_time",
        "phase",
        "jumps",
    ] {
        assert!(
            VARIABLES
                .iter()
                .any(|v| v.name == n && v.causality == Causality::Output),
            "{n}"
        );
    }
}
