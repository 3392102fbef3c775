//! The manual's variable table is the one generated from the code's
//! variable table (as modelDescription.xml is), and it names every
//! variable of the model description.

use wheel_pendulum::variables::VARIABLES;
use wheel_pendulum::variables_page::markdown;

#[test]
fn checked_in_variable_page_is_the_generated_one() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/src/variables.md");
    let on_disk = std::fs::read_to_string(path).expect("docs/src/variables.md");
    assert!(
        on_disk == markdown(),
        "docs/src/variables.md is stale: run `cargo run -p fmu -- --update`"
    );
}

#[test]
fn the_page_has_one_row_per_variable_with_its_value_reference() {
    let page = markdown();
    for v in VARIABLES {
        let row = format!("| `{}` | {} |", v.name, v.vr);
        assert_eq!(
            page.matches(&row).count(),
            1,
            "{}: one row `{row}` in the page",
            v.name
        );
    }
    let rows = page.lines().filter(|l| l.starts_with("| `")).count();
    assert!(rows >= VARIABLES.len());
}
