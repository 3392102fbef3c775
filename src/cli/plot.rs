//! The paper's simulation figure as SVG: (a) centre-of-mass and hoop-centre
//! paths, (b) x(t), (c) y(t), (d) psi_dot with its reference, (e) phi_dot,
//! (f) tau and I_q, (g) lambda_2. Rolling is drawn dashed, flight solid, as
//! in the paper.

use super::run::Row;
use crate::sim::{Outputs, Phase};
use plotters::prelude::*;
use std::path::Path;

type Getter = fn(&Outputs) -> f64;

struct Panel {
    title: &'static str,
    x_label: &'static str,
    y_label: &'static str,
    series: Vec<(&'static str, Getter, Getter, RGBColor)>,
}

pub fn paper_figure(rows: &[Row], r: f64, path: &Path) -> Result<(), String> {
    let rows: Vec<&Outputs> = rows.iter().map(|r| &r.outputs).collect();
    if rows.len() < 2 {
        return Err("nothing to plot".into());
    }
    let t: Getter = |o| o.time;
    let panels = [
        Panel {
            title: "(a) paths",
            x_label: "x (m)",
            y_label: "y (m)",
            series: vec![
                ("centre of mass", |o| o.x_com, |o| o.y_com, BLUE),
                ("hoop centre", |o| o.x, |o| o.y, RED),
            ],
        },
        Panel {
            title: "(b) x(t)",
            x_label: "t (s)",
            y_label: "x (m)",
            series: vec![("x_com", t, |o| o.x_com, BLUE), ("x", t, |o| o.x, RED)],
        },
        Panel {
            title: "(c) y(t)",
            x_label: "t (s)",
            y_label: "y (m)",
            series: vec![("y_com", t, |o| o.y_com, BLUE), ("y", t, |o| o.y, RED)],
        },
        Panel {
            title: "(d) relative pendulum rate",
            x_label: "t (s)",
            y_label: "psi_dot (rad/s)",
            series: vec![
                ("psi_dot_ref", t, |o| o.psi_dot_target, BLACK),
                ("psi_dot", t, |o| o.psi_dot, BLUE),
            ],
        },
        Panel {
            title: "(e) wheel rate",
            x_label: "t (s)",
            y_label: "phi_dot (rad/s)",
            series: vec![("phi_dot", t, |o| o.phi_dot, BLUE)],
        },
        Panel {
            title: "(f) motor torque",
            x_label: "t (s)",
            y_label: "tau (N m)",
            series: vec![("tau", t, |o| o.tau, BLUE)],
        },
        Panel {
            title: "(g) normal reaction",
            x_label: "t (s)",
            y_label: "lambda_2 (N)",
            series: vec![("lambda_2", t, |o| o.lambda_2, BLUE)],
        },
    ];

    let root = SVGBackend::new(path, (1200, 1500)).into_drawing_area();
    let e = |e: &dyn std::fmt::Display| format!("plot {}: {e}", path.display());
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let title = format!("wheelbot: hoop radius {r} m; dashed = rolling, solid = flight");
    let root = root.titled(&title, ("sans-serif", 22)).map_err(|x| e(&x))?;
    let cells = root.split_evenly((4, 2));
    for (panel, area) in panels.iter().zip(cells.iter()) {
        draw_panel(panel, &rows, area).map_err(|x| e(&x))?;
    }
    // Panel (f)'s second quantity: I_q on its own axis in the spare cell.
    let iq = Panel {
        title: "(f') motor current",
        x_label: "t (s)",
        y_label: "I_q (A)",
        series: vec![("I_q", t, |o| o.i_q, RED)],
    };
    draw_panel(&iq, &rows, &cells[7]).map_err(|x| e(&x))?;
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
    for &(name, fx, fy, color) in &p.series {
        // Split into runs of one phase: dashed while rolling, solid in flight.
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
            let drawn = if phase == Phase::Flight {
                chart.draw_series(LineSeries::new(pts, style))?
            } else {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, style))?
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
