//! `sweep --plot`: one figure of the sweep's rows. Over one parameter a
//! line; over two a heat map (a grid) or coloured points (a Latin
//! hypercube), each with a colour bar that names the figure and its unit.
//! Every point and cell lies inside the axes; rows without the figure are
//! counted in a note above them.

use super::figure::{self, Figure, Line, Panel, BLUE_, CAPTION, FONT, LEGEND, TICK, VERMILION};
use crate::design::sweep::Vary;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
use std::path::Path;

/// The unit of a sweep figure (a column of its CSV), by its name.
pub fn unit(figure: &str) -> &'static str {
    if figure.ends_with("_body_lengths") {
        "body lengths"
    } else if figure.ends_with("_time") {
        "s"
    } else if matches!(figure, "landing_x" | "apex_y") {
        "m"
    } else {
        "count"
    }
}

/// `apex_body_lengths (body lengths)`.
pub fn labelled(figure: &str) -> String {
    format!("{figure} ({})", unit(figure))
}

/// Points of `(parameters, value)`, drawn as the axes ask.
pub struct SweepFigure<'a> {
    pub axes: &'a [Vary],
    pub figure: &'a str,
    pub points: &'a [(Vec<f64>, f64)],
    pub is_grid: bool,
    pub note: Option<&'a str>,
}

pub fn plot(f: &SweepFigure, path: &Path) -> Result<(), String> {
    match f.axes.len() {
        1 | 2 => figure::render(f, "--plot", path),
        n => Err(format!("--plot: vary one or two parameters, not {n}")),
    }
}

/// A range that holds every value with a margin on both sides, so that
/// a point's marker does not sit on the frame.
fn range_of(lo: f64, hi: f64) -> (f64, f64) {
    figure::padded(lo.min(hi), lo.max(hi))
}

fn value_span(points: &[(Vec<f64>, f64)]) -> (f64, f64) {
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if lo < hi {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 0.5, lo + 0.5)
    } else {
        (0.0, 1.0)
    }
}

fn colour(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    ViridisRGB.get_color_normalized(v, lo, hi)
}

impl Figure for SweepFigure<'_> {
    fn size(&self) -> (u32, u32) {
        if self.axes.len() == 1 {
            (900, 600)
        } else {
            (1000, 760)
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        if self.axes.len() == 1 {
            return self.draw_line(root);
        }
        self.draw_map(root)
    }
}

impl SweepFigure<'_> {
    fn draw_line<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let a = &self.axes[0];
        let mut pts: Vec<(f64, f64)> = self.points.iter().map(|p| (p.0[0], p.1)).collect();
        pts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut line = Line::new(self.figure, BLUE_, pts);
        line.markers = true;
        let mut p = Panel::new(
            &format!("{} over {}", self.figure, a.name),
            &a.name,
            &labelled(self.figure),
            vec![line],
        );
        // The varied range whatever the rows hold, with room for the
        // markers at its ends.
        p.x_range = Some(range_of(a.lo, a.hi));
        p.note = self.note.map(str::to_string);
        figure::draw_panel(root, root, &p)
    }

    fn draw_map<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (map, bar) = root.split_horizontally(root.dim_in_pixel().0 - 170);
        let (ax, ay) = (&self.axes[0], &self.axes[1]);
        let span = value_span(self.points);
        // A grid's cells reach half a step either side of their point.
        let half = |a: &Vary| match a.n {
            Some(n) if n > 1 && self.is_grid => (a.hi - a.lo).abs() / (n - 1) as f64 / 2.0,
            _ => 0.0,
        };
        let (hx, hy) = (half(ax), half(ay));
        let xr = if hx > 0.0 {
            (ax.lo.min(ax.hi) - hx, ax.lo.max(ax.hi) + hx)
        } else {
            range_of(ax.lo, ax.hi)
        };
        let yr = if hy > 0.0 {
            (ay.lo.min(ay.hi) - hy, ay.lo.max(ay.hi) + hy)
        } else {
            range_of(ay.lo, ay.hi)
        };
        let title = if self.points.is_empty() {
            format!("{}: no values", self.figure)
        } else if self.is_grid {
            format!("{} over {} and {}", self.figure, ax.name, ay.name)
        } else {
            format!(
                "{} over {} and {} ({} samples)",
                self.figure,
                ax.name,
                ay.name,
                self.points.len()
            )
        };
        let top = 12 + (CAPTION * 1.3) as i32 + if self.note.is_some() { 22 } else { 0 };
        let mut c = ChartBuilder::on(&map)
            .margin_top(top)
            .margin_left(6)
            .margin_right(10)
            .margin_bottom(6)
            .x_label_area_size(50)
            .y_label_area_size(92)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(figure::err)?;
        c.configure_mesh()
            .disable_mesh()
            .x_labels(6)
            .y_labels(6)
            .x_label_style((FONT, TICK))
            .y_label_style((FONT, TICK))
            .axis_desc_style((FONT, figure::AXIS))
            .x_desc(ax.name.as_str())
            .y_desc(ay.name.as_str())
            .draw()
            .map_err(figure::err)?;
        if self.is_grid {
            c.draw_series(self.points.iter().map(|(p, v)| {
                Rectangle::new(
                    [(p[0] - hx, p[1] - hy), (p[0] + hx, p[1] + hy)],
                    colour(*v, span).filled(),
                )
            }))
            .map_err(figure::err)?;
        } else {
            c.draw_series(
                self.points
                    .iter()
                    .map(|(p, v)| Circle::new((p[0], p[1]), 6, colour(*v, span).filled())),
            )
            .map_err(figure::err)?;
        }
        let (px, py) = c.plotting_area().get_pixel_range();
        root.draw(&Rectangle::new(
            [(px.start, py.start), (px.end - 1, py.end - 1)],
            BLACK.stroke_width(1),
        ))
        .map_err(figure::err)?;
        figure::text_at(root, &title, (16, 12), CAPTION, BLACK)?;
        if let Some(n) = self.note {
            figure::text_at(
                root,
                n,
                (16, 12 + (CAPTION * 1.3) as i32),
                LEGEND,
                VERMILION,
            )?;
        }
        // The colour bar: the figure's values top to bottom, its name and
        // unit beside it, on the rows' own axis.
        let mut b = ChartBuilder::on(&bar)
            .margin_top(top)
            .margin_bottom(56)
            .margin_left(10)
            .margin_right(4)
            .set_label_area_size(LabelAreaPosition::Right, 96)
            .build_cartesian_2d(0.0..1.0, span.0..span.1)
            .map_err(figure::err)?;
        b.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(6)
            .y_label_style((FONT, TICK))
            .axis_desc_style((FONT, figure::AXIS))
            .y_desc(labelled(self.figure))
            .draw()
            .map_err(figure::err)?;
        let n = 120;
        b.draw_series((0..n).map(|i| {
            let (a, e) = (
                span.0 + (span.1 - span.0) * i as f64 / n as f64,
                span.0 + (span.1 - span.0) * (i + 1) as f64 / n as f64,
            );
            Rectangle::new([(0.0, a), (1.0, e)], colour((a + e) / 2.0, span).filled())
        }))
        .map_err(figure::err)?;
        let (bx, by) = b.plotting_area().get_pixel_range();
        root.draw(&Rectangle::new(
            [(bx.start, by.start), (bx.end - 1, by.end - 1)],
            BLACK.stroke_width(1),
        ))
        .map_err(figure::err)?;
        Ok(())
    }
}
