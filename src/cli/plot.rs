//! The run as figures (SVG or PNG, by the file name; see [`super::figure`]).
//!
//! - [`paper_figure`]: the panels of the paper's simulation figure, (a)
//!   centre-of-mass and hoop-centre paths, (b) x(t), (c) y(t), (d) psi_dot
//!   with its reference, (e) phi_dot, (f) tau, (g) lambda_2, (h) I_q, over
//!   the whole run. Rolling is drawn dashed, slipping dotted, flight solid
//!   (the paper draws rolling dashed and flight solid); each flight is
//!   shaded and numbered above the time panels.
//! - [`jumps_figure`]: the flights up close (a 0.1 s flight is a sliver on
//!   a run's whole time axis): the first jump alone, where the model's
//!   slip and lift-off happen, then every flight's heights, the pendulum
//!   rate, the contact forces, the slip velocity and the energy balance.

use super::figure::{self, Band, Figure, Line, Panel, BLUE_, GREY, PURPLE, VERMILION};
use super::run::{Flight, Row};
use crate::sim::Outputs;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

type Getter = fn(&Outputs) -> f64;

/// A curve over the rows, with the rows' phases (its line style).
fn line(rows: &[&Outputs], name: &str, colour: RGBColor, x: Getter, y: Getter) -> Line {
    Line {
        name: name.to_string(),
        colour,
        points: rows.iter().map(|o| (x(o), y(o))).collect(),
        phases: Some(rows.iter().map(|o| o.phase).collect()),
        markers: false,
    }
}

fn t(o: &Outputs) -> f64 {
    o.time
}

fn timed(
    rows: &[&Outputs],
    title: &str,
    y_label: &str,
    curves: &[(&str, Getter, RGBColor)],
) -> Panel {
    Panel::new(
        title,
        "t (s)",
        y_label,
        curves
            .iter()
            .map(|&(n, g, c)| line(rows, n, c, t, g))
            .collect(),
    )
}

fn paths(rows: &[&Outputs], title: &str) -> Panel {
    Panel::new(
        title,
        "x (m)",
        "y (m)",
        vec![
            line(rows, "centre of mass", BLUE_, |o| o.x_com, |o| o.y_com),
            line(rows, "hoop centre", VERMILION, |o| o.x, |o| o.y),
        ],
    )
}

fn bands(flights: &[Flight]) -> Vec<Band> {
    flights
        .iter()
        .enumerate()
        .map(|(i, f)| Band {
            number: i + 1,
            from: f.liftoff_time,
            to: f.landing_time,
        })
        .collect()
}

/// Panels in a grid under a title.
struct Grid {
    title: String,
    panels: Vec<Panel>,
    cols: usize,
}

impl Figure for Grid {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.cols) as u32;
        (600 * self.cols as u32, figure::TITLE_HEIGHT + 390 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        figure::title(root, &self.title)?;
        let rows = self.panels.len().div_ceil(self.cols);
        let cells = figure::cells(root, rows, self.cols);
        for (p, area) in self.panels.iter().zip(cells.iter()) {
            figure::draw_panel(root, area, p)?;
        }
        Ok(())
    }
}

const PSI_DOT: [(&str, Getter, RGBColor); 2] = [
    ("psi_dot_ref", |o| o.psi_dot_target, GREY),
    ("psi_dot", |o| o.psi_dot, BLUE_),
];

const FORCES: [(&str, Getter, RGBColor); 2] = [
    ("lambda_2 (normal)", |o| o.lambda_2, BLUE_),
    (
        "lambda_1 (friction, the paper's sign)",
        |o| o.lambda_1,
        VERMILION,
    ),
];

pub fn paper_figure(rows: &[Row], flights: &[Flight], r: f64, path: &Path) -> Result<(), String> {
    let rows: Vec<&Outputs> = rows.iter().map(|r| &r.outputs).collect();
    if rows.len() < 2 {
        return Err(format!(
            "--plot {}: nothing to plot (fewer than two rows)",
            path.display()
        ));
    }
    let mut panels = vec![
        paths(&rows, "(a) paths"),
        timed(
            &rows,
            "(b) x(t)",
            "x (m)",
            &[("x_com", |o| o.x_com, BLUE_), ("x", |o| o.x, VERMILION)],
        ),
        timed(
            &rows,
            "(c) y(t)",
            "y (m)",
            &[("y_com", |o| o.y_com, BLUE_), ("y", |o| o.y, VERMILION)],
        ),
        timed(
            &rows,
            "(d) relative pendulum rate",
            "psi_dot (rad/s)",
            &PSI_DOT,
        ),
        timed(
            &rows,
            "(e) wheel rate",
            "phi_dot (rad/s)",
            &[("phi_dot", |o| o.phi_dot, BLUE_)],
        ),
        timed(
            &rows,
            "(f) motor torque",
            "tau (N m)",
            &[("tau", |o| o.tau, BLUE_)],
        ),
        timed(
            &rows,
            "(g) normal reaction",
            "lambda_2 (N)",
            &[("lambda_2", |o| o.lambda_2, BLUE_)],
        ),
        timed(
            &rows,
            "(h) motor current",
            "I_q (A)",
            &[("I_q", |o| o.i_q, VERMILION)],
        ),
    ];
    for p in panels.iter_mut().skip(1) {
        p.bands = bands(flights);
    }
    let fig = Grid {
        title: format!(
            "wheelbot, hoop radius {r} m: dashed rolling, dotted slipping, solid flight; {} flight(s) shaded",
            flights.len()
        ),
        panels,
        cols: 2,
    };
    figure::render(&fig, "--plot", path)
}

/// The flights up close: the first jump alone, then from just before the
/// first lift-off to the end.
pub fn jumps_figure(rows: &[Row], flights: &[Flight], r: f64, path: &Path) -> Result<(), String> {
    let rows: Vec<&Outputs> = rows.iter().map(|r| &r.outputs).collect();
    let Some(first) = flights.first() else {
        return Err(format!("--plot {}: no flight to plot", path.display()));
    };
    let t_end = rows.last().map_or(first.liftoff_time, |o| o.time);
    let t0 = (first.liftoff_time - 0.05 * (t_end - first.liftoff_time).max(0.2)).max(0.0);
    let shown: Vec<&Outputs> = rows.iter().copied().filter(|o| o.time >= t0).collect();
    if shown.len() < 2 {
        return Err(format!(
            "--plot {}: nothing to plot (fewer than two rows)",
            path.display()
        ));
    }
    // The first jump with as much time around it as it lasts (at least
    // 20 ms): the slip before lift-off and the landing's impact show.
    let land = first.landing_time.unwrap_or(t_end);
    let d = (land - first.liftoff_time).max(0.02);
    let zoom = (
        (first.liftoff_time - 0.5 * d).max(rows[0].time),
        (land + 0.5 * d).min(t_end),
    );
    let all = bands(flights);
    let mut panels = vec![
        paths(&shown, "(a) paths in the jumps"),
        timed(
            &rows,
            "(b) the first jump: heights",
            "y (m)",
            &[("y_com", |o| o.y_com, BLUE_), ("y", |o| o.y, VERMILION)],
        ),
        timed(&rows, "(c) the first jump: contact forces", "N", &FORCES),
        timed(
            &shown,
            "(d) every flight: heights",
            "y (m)",
            &[("y_com", |o| o.y_com, BLUE_), ("y", |o| o.y, VERMILION)],
        ),
        timed(
            &shown,
            "(e) relative pendulum rate",
            "psi_dot (rad/s)",
            &PSI_DOT,
        ),
        timed(&shown, "(f) contact forces", "N", &FORCES),
        timed(
            &shown,
            "(g) contact-point slip velocity",
            "v_slip (m/s)",
            &[("v_slip", |o| o.v_slip, BLUE_)],
        ),
        timed(
            &shown,
            "(h) energy balance",
            "J",
            &[
                ("energy", |o| o.energy, BLUE_),
                ("motor_work", |o| o.motor_work, GREY),
                ("friction_loss", |o| o.friction_loss, VERMILION),
                ("impact_loss", |o| o.impact_loss, PURPLE),
            ],
        ),
    ];
    for p in panels.iter_mut().skip(1).take(2) {
        p.x_range = Some(zoom);
        p.bands = all.clone();
    }
    for p in panels.iter_mut().skip(3) {
        p.bands = all.clone();
    }
    let fig = Grid {
        title: format!(
            "wheelbot jumps: {} flight(s), highest apex {:.3} body lengths (2R = {:.3} m)",
            flights.len(),
            flights
                .iter()
                .map(|f| f.apex_body_lengths)
                .fold(f64::NEG_INFINITY, f64::max),
            2.0 * r
        ),
        panels,
        cols: 2,
    };
    figure::render(&fig, "--plot", path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Red team: a plot error did not name the file.
    #[test]
    fn plot_errors_name_the_file() {
        let dir = std::env::temp_dir().join(format!("wb-plot-{}", std::process::id()));
        let p = dir.join("none").join("p.svg");
        let one = [Row {
            outputs: crate::sim::Stepper::new(crate::sim::Config::default())
                .unwrap()
                .outputs(),
            event: None,
        }];
        let name = p.display().to_string();
        let e = paper_figure(&one, &[], 0.076, &p).unwrap_err();
        assert!(e.contains(&name), "{e}");
        let e = jumps_figure(&one, &[], 0.076, &p).unwrap_err();
        assert!(e.contains(&name), "{e}");
        // Enough rows, but the file cannot be written (its directory is
        // missing): the drawing backend's error, with the file.
        let two = [one[0], one[0]];
        let e = paper_figure(&two, &[], 0.076, &p).unwrap_err();
        assert!(e.contains(&name), "{e}");
    }
}
