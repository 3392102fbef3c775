//! The run as SVG figures.
//!
//! - [`paper_figure`]: the panels of the paper's simulation figure, (a)
//!   centre-of-mass and hoop-centre paths, (b) x(t), (c) y(t), (d) psi_dot
//!   with its reference, (e) phi_dot, (f) tau and I_q, (g) lambda_2, over
//!   the whole run. Rolling is drawn dashed, slipping dotted, flight solid
//!   (the paper draws rolling dashed and flight solid); each flight is
//!   shaded and numbered in the time panels.
//! - [`jumps_figure`]: the same story zoomed on the flights (a 0.1 s
//!   flight is a sliver on a run's whole time axis): heights and paths,
//!   contact forces, the slip velocity, and the energy balance.

use super::run::{Flight, Row};
use crate::sim::{Outputs, Phase};
use plotters::prelude::*;
use std::path::Path;

type Getter = fn(&Outputs) -> f64;

struct Panel {
    title: &'static str,
    x_label: &'static str,
    y_label: &'static str,
    series: Vec<(&'static str, Getter, Getter, RGBColor)>,
    /// A time axis: shade the flights.
    timed: bool,
}

fn t(o: &Outputs) -> f64 {
    o.time
}

fn panel(
    title: &'static str,
    y_label: &'static str,
    series: Vec<(&'static str, Getter, RGBColor)>,
) -> Panel {
    Panel {
        title,
        x_label: "t (s)",
        y_label,
        series: series
            .into_iter()
            .map(|(n, g, c)| (n, t as Getter, g, c))
            .collect(),
        timed: true,
    }
}

fn paths_panel(title: &'static str) -> Panel {
    Panel {
        title,
        x_label: "x (m)",
        y_label: "y (m)",
        series: vec![
            ("centre of mass", |o| o.x_com, |o| o.y_com, BLUE),
            ("hoop centre", |o| o.x, |o| o.y, RED),
        ],
        timed: false,
    }
}

pub fn paper_figure(rows: &[Row], flights: &[Flight], r: f64, path: &Path) -> Result<(), String> {
    let rows: Vec<&Outputs> = rows.iter().map(|r| &r.outputs).collect();
    if rows.len() < 2 {
        return Err(format!(
            "plot {}: nothing to plot (fewer than two rows)",
            path.display()
        ));
    }
    let panels = [
        paths_panel("(a) paths"),
        panel(
            "(b) x(t)",
            "x (m)",
            vec![("x_com", |o| o.x_com, BLUE), ("x", |o| o.x, RED)],
        ),
        panel(
            "(c) y(t)",
            "y (m)",
            vec![("y_com", |o| o.y_com, BLUE), ("y", |o| o.y, RED)],
        ),
        panel(
            "(d) relative pendulum rate",
            "psi_dot (rad/s)",
            vec![
                ("psi_dot_ref", |o| o.psi_dot_target, BLACK),
                ("psi_dot", |o| o.psi_dot, BLUE),
            ],
        ),
        panel(
            "(e) wheel rate",
            "phi_dot (rad/s)",
            vec![("phi_dot", |o| o.phi_dot, BLUE)],
        ),
        panel(
            "(f) motor torque",
            "tau (N m)",
            vec![("tau", |o| o.tau, BLUE)],
        ),
        panel(
            "(g) normal reaction",
            "lambda_2 (N)",
            vec![("lambda_2", |o| o.lambda_2, BLUE)],
        ),
        panel(
            "(f') motor current",
            "I_q (A)",
            vec![("I_q", |o| o.i_q, RED)],
        ),
    ];
    let title = format!(
        "wheelbot: hoop radius {r} m; dashed = rolling, dotted = slipping, solid = flight; {} flight(s) shaded",
        flights.len()
    );
    draw(&rows, flights, &panels, (4, 2), &title, None, path)
}

/// The flights up close: from just before the first lift-off to the end.
pub fn jumps_figure(rows: &[Row], flights: &[Flight], r: f64, path: &Path) -> Result<(), String> {
    let rows: Vec<&Outputs> = rows.iter().map(|r| &r.outputs).collect();
    let Some(first) = flights.first() else {
        return Err(format!("plot {}: no flight to plot", path.display()));
    };
    let t_end = rows.last().map_or(first.liftoff_time, |o| o.time);
    let t0 = (first.liftoff_time - 0.05 * (t_end - first.liftoff_time).max(0.2)).max(0.0);
    let panels = [
        paths_panel("(a) paths in the jumps"),
        panel(
            "(b) heights",
            "y (m)",
            vec![("y_com", |o| o.y_com, BLUE), ("y", |o| o.y, RED)],
        ),
        panel(
            "(c) relative pendulum rate",
            "psi_dot (rad/s)",
            vec![
                ("psi_dot_ref", |o| o.psi_dot_target, BLACK),
                ("psi_dot", |o| o.psi_dot, BLUE),
            ],
        ),
        panel(
            "(d) contact forces",
            "N",
            vec![
                ("lambda_2 (normal)", |o| o.lambda_2, BLUE),
                ("lambda_1 (friction, paper's sign)", |o| o.lambda_1, RED),
            ],
        ),
        panel(
            "(e) contact-point slip velocity",
            "v_slip (m/s)",
            vec![("v_slip", |o| o.v_slip, BLUE)],
        ),
        panel(
            "(f) energy balance",
            "J",
            vec![
                ("energy", |o| o.energy, BLUE),
                ("motor_work", |o| o.motor_work, BLACK),
                ("friction_loss", |o| o.friction_loss, RED),
                ("impact_loss", |o| o.impact_loss, MAGENTA),
            ],
        ),
    ];
    let title = format!(
        "wheelbot jumps: {} flight(s), highest apex {:.3} body lengths (2R = {:.3} m)",
        flights.len(),
        flights
            .iter()
            .map(|f| f.apex_body_lengths)
            .fold(f64::NEG_INFINITY, f64::max),
        2.0 * r
    );
    draw(&rows, flights, &panels, (3, 2), &title, Some(t0), path)
}

fn draw(
    rows: &[&Outputs],
    flights: &[Flight],
    panels: &[Panel],
    grid: (usize, usize),
    title: &str,
    from: Option<f64>,
    path: &Path,
) -> Result<(), String> {
    let shown: Vec<&Outputs> = match from {
        Some(t0) => rows.iter().copied().filter(|o| o.time >= t0).collect(),
        None => rows.to_vec(),
    };
    if shown.len() < 2 {
        return Err(format!(
            "plot {}: nothing to plot (fewer than two rows)",
            path.display()
        ));
    }
    let height = 375 * grid.0 as u32;
    let root = SVGBackend::new(path, (1200, height)).into_drawing_area();
    let e = |e: &dyn std::fmt::Display| format!("plot {}: {e}", path.display());
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(|x| e(&x))?;
    let cells = root.split_evenly(grid);
    for (p, area) in panels.iter().zip(cells.iter()) {
        draw_panel(p, &shown, flights, area).map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

fn bounds(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    rows: &[&Outputs],
    flights: &[Flight],
    area: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (x0, x1) = bounds(
        p.series
            .iter()
            .flat_map(|s| rows.iter().map(move |o| (s.1)(o))),
    );
    let (y0, y1) = bounds(
        p.series
            .iter()
            .flat_map(|s| rows.iter().map(move |o| (s.2)(o))),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(p.title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label)
        .y_desc(p.y_label)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    if p.timed {
        // Each flight shaded, numbered at its top.
        for (i, f) in flights.iter().enumerate() {
            let a = f.liftoff_time.max(x0);
            let b = f.landing_time.unwrap_or(x1).min(x1);
            if b <= a {
                continue;
            }
            chart.draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                RGBColor(255, 200, 120).mix(0.35).filled(),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                format!("{}", i + 1),
                (a, y1 - 0.04 * (y1 - y0)),
                ("sans-serif", 13),
            )))?;
        }
    }
    for &(name, fx, fy, color) in &p.series {
        // Split into runs of one phase: dashed while rolling, dotted while
        // slipping, solid in flight.
        let mut start = 0;
        let mut labelled = false;
        while start < rows.len() {
            let phase = rows[start].phase;
            let mut end = start + 1;
            while end < rows.len() && rows[end].phase == phase {
                end += 1;
            }
            // Overlap by one point so the runs join up.
            let pts: Vec<(f64, f64)> = rows[start..(end + 1).min(rows.len())]
                .iter()
                .map(|o| (fx(o), fy(o)))
                .collect();
            let style = color.stroke_width(2);
            let drawn = match phase {
                Phase::Flight => chart.draw_series(LineSeries::new(pts, style))?,
                Phase::Rolling => chart.draw_series(DashedLineSeries::new(pts, 6, 4, style))?,
                Phase::Slipping => chart.draw_series(DashedLineSeries::new(pts, 2, 3, style))?,
            };
            if !labelled {
                drawn.label(name).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
                labelled = true;
            }
            start = end;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    Ok(())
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
