//! modelDescription.xml, written with quick-xml from the variable table.
//!
//! The GUID is derived from the content: the document is written once with
//! an empty GUID, hashed, and written again with the hash. Any change to a
//! variable, unit, start value or capability therefore changes the GUID, and
//! a master holding an old description is refused at fmi2Instantiate.

use crate::hash::{fnv1a_128, guid_string};
use crate::logging::Category;
use crate::model::{Model, Value};
use crate::variables::{Causality, VarType, Variable, BASE_UNITS, UNITS, VARIABLES};
use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;
use std::io;
use std::sync::OnceLock;

pub const MODEL_IDENTIFIER: &str = "WheelPendulum";
pub const MODEL_NAME: &str = "WheelPendulum";

/// DefaultExperiment: the paper's vertical jump lands before 5.4 s; the
/// full contact model's repeated jumps are shown to 8 s (the main job's
/// run); 1 kHz is the robot's control rate.
pub const DEFAULT_START: f64 = 0.0;
pub const DEFAULT_STOP: f64 = 8.0;
pub const DEFAULT_STEP: f64 = 1e-3;

/// A float as XML: the shortest text that reads back as the same f64.
fn num(x: f64) -> String {
    format!("{x:?}")
}

/// The start value of `v` as modelDescription.xml declares it: exactly what
/// a fresh instance holds (the FMU applies its own start values).
pub fn start_value(v: &Variable) -> Option<String> {
    if !v.has_start() {
        return None;
    }
    Some(match Model::new().stored(v)? {
        Value::Real(x) => num(x),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s,
    })
}

/// 1-based index of `v` in ModelVariables (what ModelStructure refers to).
fn index_of(v: &Variable) -> usize {
    VARIABLES
        .iter()
        .position(|w| w.name == v.name)
        .expect("in table")
        + 1
}

fn write(guid: &str) -> io::Result<String> {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let tool = concat!("wheelbot fmu ", env!("CARGO_PKG_VERSION"));
    w.create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "2.0"),
            ("modelName", MODEL_NAME),
            ("guid", guid),
            (
                "description",
                "Pendulum-driven rolling, jumping wheel (hoop with a motor-driven internal pendulum): \
                 rolling and flight, lift-off and landing located in time",
            ),
            ("generationTool", tool),
            ("variableNamingConvention", "flat"),
            ("numberOfEventIndicators", "0"),
        ])
        .write_inner_content(|w| {
            w.create_element("CoSimulation")
                .with_attributes([
                    ("modelIdentifier", MODEL_IDENTIFIER),
                    ("needsExecutionTool", "false"),
                    ("canHandleVariableCommunicationStepSize", "true"),
                    ("canInterpolateInputs", "false"),
                    ("maxOutputDerivativeOrder", "0"),
                    ("canRunAsynchronuously", "false"),
                    ("canBeInstantiatedOnlyOncePerProcess", "false"),
                    ("canNotUseMemoryManagementFunctions", "true"),
                    ("canGetAndSetFMUstate", "true"),
                    ("canSerializeFMUstate", "true"),
                    ("providesDirectionalDerivative", "false"),
                ])
                .write_empty()?;
            write_units(w)?;
            w.create_element("LogCategories").write_inner_content(|w| {
                for c in Category::ALL {
                    w.create_element("Category")
                        .with_attributes([
                            ("name", c.name().to_str().expect("ASCII")),
                            ("description", c.description()),
                        ])
                        .write_empty()?;
                }
                Ok(())
            })?;
            w.create_element("DefaultExperiment")
                .with_attributes([
                    ("startTime", num(DEFAULT_START).as_str()),
                    ("stopTime", num(DEFAULT_STOP).as_str()),
                    ("tolerance", num(Model::new().config().rtol).as_str()),
                    ("stepSize", num(DEFAULT_STEP).as_str()),
                ])
                .write_empty()?;
            w.create_element("ModelVariables").write_inner_content(|w| {
                for v in VARIABLES {
                    write_variable(w, v)?;
                }
                Ok(())
            })?;
            write_structure(w)?;
            Ok(())
        })?;
    let mut s = String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8");
    s.push('\n');
    Ok(s)
}

fn write_units(w: &mut Writer<Vec<u8>>) -> io::Result<()> {
    w.create_element("UnitDefinitions")
        .write_inner_content(|w| {
            for u in UNITS {
                let exps: Vec<(String, String)> = BASE_UNITS
                    .iter()
                    .zip(u.exponents)
                    .filter(|(_, e)| *e != 0)
                    .map(|(n, e)| (n.to_string(), e.to_string()))
                    .chain(
                        (u.factor != 1.0)
                            .then(|| ("factor".to_string(), format!("{:?}", u.factor))),
                    )
                    .collect();
                w.create_element("Unit")
                    .with_attribute(("name", u.name))
                    .write_inner_content(|w| {
                        w.create_element("BaseUnit")
                            .with_attributes(exps.iter().map(|(n, e)| (n.as_str(), e.as_str())))
                            .write_empty()?;
                        Ok(())
                    })?;
            }
            Ok(())
        })?;
    Ok(())
}

fn write_variable(w: &mut Writer<Vec<u8>>, v: &Variable) -> io::Result<()> {
    let vr = v.vr.to_string();
    let mut attrs = vec![
        ("name", v.name),
        ("valueReference", vr.as_str()),
        ("description", v.description),
        ("causality", v.causality.xml_name()),
        ("variability", v.variability.xml_name()),
    ];
    if let Some(i) = v.initial() {
        attrs.push(("initial", i));
    }
    let start = start_value(v);
    let (lo, hi) = match v.range.map(|r| r.xml()) {
        Some((lo, hi)) => (Some(lo), Some(hi)),
        None => (None, None),
    };
    w.create_element("ScalarVariable")
        .with_attributes(attrs)
        .write_inner_content(|w| {
            let mut e = w.create_element(v.ty.xml_name());
            if let Some(u) = v.unit {
                e = e.with_attribute(("unit", u));
            }
            if let (Some(lo), Some(hi)) = (&lo, &hi) {
                e = e.with_attributes([("min", lo.as_str()), ("max", hi.as_str())]);
            }
            if let Some(s) = &start {
                e = e.with_attribute(("start", s.as_str()));
            }
            e.write_empty()?;
            Ok(())
        })?;
    Ok(())
}

/// Outputs: every output. InitialUnknowns: every output, since all are
/// `calculated` (their initial values follow from parameters and inputs;
/// no `dependencies` attribute means they may depend on all of them).
fn write_structure(w: &mut Writer<Vec<u8>>) -> io::Result<()> {
    let outputs: Vec<String> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| index_of(v).to_string())
        .collect();
    w.create_element("ModelStructure")
        .write_inner_content(|w| {
            for list in ["Outputs", "InitialUnknowns"] {
                w.create_element(list).write_inner_content(|w| {
                    for i in &outputs {
                        w.create_element("Unknown")
                            .with_attribute(("index", i.as_str()))
                            .write_empty()?;
                    }
                    Ok(())
                })?;
            }
            Ok(())
        })?;
    Ok(())
}

struct Generated {
    guid: String,
    xml: String,
}

fn generated() -> &'static Generated {
    static G: OnceLock<Generated> = OnceLock::new();
    G.get_or_init(|| {
        let draft = write("").expect("writing to memory cannot fail");
        let guid = guid_string(fnv1a_128(draft.as_bytes()));
        let xml = write(&guid).expect("writing to memory cannot fail");
        Generated { guid, xml }
    })
}

/// The content-derived GUID (also what fmi2Instantiate checks).
pub fn guid() -> &'static str {
    &generated().guid
}

/// The complete modelDescription.xml.
pub fn xml() -> &'static str {
    &generated().xml
}

/// documentation/index.html: the variable table, from the same source.
pub fn documentation_html() -> String {
    fn esc(s: &str) -> String {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    }
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str(&format!("<title>{MODEL_NAME}</title>"));
    h.push_str("<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}</style></head><body>\n");
    h.push_str(&format!("<h1>{MODEL_NAME}</h1>\n"));
    h.push_str(
        "<p>FMI 2.0 Co-Simulation FMU of a pendulum-driven rolling, jumping wheel: a hoop \
         with a motor-driven internal pendulum. Inside each <code>fmi2DoStep</code> an adaptive \
         Dormand&ndash;Prince 5(4) integrator (tolerance <code>rtol</code>) runs the rolling and \
         flight dynamics; lift-off (normal force reaching zero with the centre of mass rising) \
         and landing are located in time. At the first landing <code>fmi2DoStep</code> returns \
         <code>fmi2Discard</code> with <code>fmi2Terminated</code> and the landing time as the \
         last successful time.</p>\n",
    );
    h.push_str(&format!("<p>GUID <code>{}</code></p>\n", guid()));
    h.push_str("<table><tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>\n");
    for v in VARIABLES {
        let ty = match v.ty {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::String => "String",
        };
        h.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{ty}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(v.name),
            v.vr,
            v.causality.xml_name(),
            v.variability.xml_name(),
            esc(v.unit.unwrap_or("")),
            esc(&start_value(v).unwrap_or_default()),
            esc(v.description),
        ));
    }
    h.push_str("</table>\n</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guid_follows_content() {
        assert!(xml().contains(guid()));
        assert_ne!(write("").unwrap(), write("x").unwrap());
        // Deterministic: the same table gives the same document.
        assert_eq!(write(guid()).unwrap(), xml());
    }

    #[test]
    fn start_values_read_back_exactly() {
        for v in VARIABLES {
            if let (Some(s), Some(Value::Real(x))) = (start_value(v), Model::new().stored(v)) {
                assert_eq!(s.parse::<f64>().unwrap(), x, "{}", v.name);
            }
        }
    }
}
