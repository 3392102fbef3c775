//! What every figure of the commands shares, so that each is fit for a
//! report: the format by the file name (`.svg`, `.png`; anything else is
//! refused before any work), the text sizes, and panels whose caption,
//! legend and flight numbers sit above the axes (they cover no data),
//! whose ranges hold every point drawn, and whose flight numbers never
//! print over each other (flights too close to number one by one share a
//! label, "6–12").
//!
//! Sizes: at 100 % one pixel of the figure is one CSS pixel (1/96 in), so
//! 9 pt is 12 px. plotters writes an SVG `font-size` of its size / 1.24
//! (and draws a PNG's text a little larger), so no size below
//! [`MIN_TEXT`] is used.

use crate::sim::Phase;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub const FONT: &str = "sans-serif";
/// The smallest text size used: 15 / 1.24 = 12.1 px, above 9 pt.
pub const MIN_TEXT: f64 = 15.0;
pub const TICK: f64 = MIN_TEXT;
pub const LEGEND: f64 = MIN_TEXT;
pub const AXIS: f64 = 16.0;
pub const CAPTION: f64 = 18.0;
pub const TITLE: f64 = 22.0;

/// Line colours (Okabe and Ito's palette, told apart with the common
/// colour-vision deficiencies; black is kept for axes and frames).
pub const BLUE_: RGBColor = RGBColor(0, 114, 178);
pub const VERMILION: RGBColor = RGBColor(213, 94, 0);
pub const GREEN_: RGBColor = RGBColor(0, 158, 115);
pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
pub const SKY: RGBColor = RGBColor(86, 180, 233);
pub const GREY: RGBColor = RGBColor(90, 90, 90);
/// The shading of flights, alternating: a bounce starts where the flight
/// before it ends, and two tints keep them apart.
const BANDS: [RGBColor; 2] = [RGBColor(255, 196, 110), RGBColor(255, 226, 176)];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Svg,
    Png,
}

/// The format a figure's file name asks for: `.svg` or `.png` (any
/// case); anything else is an error naming the argument.
pub fn format_of(arg: &str, path: &Path) -> Result<Format, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => Ok(Format::Svg),
        Some("png") if cfg!(feature = "png") => Ok(Format::Png),
        Some("png") => Err(format!(
            "{arg} {}: this build has no PNG figures (the `png` feature); use .svg",
            path.display()
        )),
        _ => Err(format!(
            "{arg} {}: a figure is .png or .svg (the file name's ending chooses the format)",
            path.display()
        )),
    }
}

/// `run.png` -> `run_jumps.png`: a second figure next to the first, in
/// its format.
pub fn companion(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("run");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("svg");
    path.with_file_name(format!("{stem}_{suffix}.{ext}"))
}

/// A figure drawn on any plotters backend.
pub trait Figure {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// The drawing error as text (the caller names the file).
pub fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Registers the embedded font for the text of PNG figures (and for the
/// text sizes plotters measures to lay out either format).
fn fonts() {
    #[cfg(feature = "png")]
    {
        static ONCE: std::sync::Once = std::sync::Once::new();
        ONCE.call_once(|| {
            let regular = dejavu::sans::regular();
            // The font is a valid TrueType file by construction.
            let _ = plotters::style::register_font(FONT, FontStyle::Normal, regular);
            let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
        });
    }
}

std::thread_local! {
    /// Drawing a PNG: wide lines go as separate segments (plotters' bitmap
    /// backend fills a wide polyline as one polygon of its whole outline,
    /// and a curve that doubles back on itself then leaves stray pixels,
    /// outside the axes too).
    static SEGMENTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Draws `fig` into `path`, in the format its name asks for; errors name
/// the file.
pub fn render(fig: &impl Figure, arg: &str, path: &Path) -> Result<(), String> {
    let named = |e: String| format!("{arg} {}: {e}", path.display());
    let format = format_of(arg, path)?;
    fonts();
    match format {
        Format::Svg => {
            let root = SVGBackend::new(path, fig.size()).into_drawing_area();
            root.fill(&WHITE).map_err(err).map_err(named)?;
            fig.draw(&root).map_err(named)?;
            root.present().map_err(err).map_err(named)
        }
        #[cfg(feature = "png")]
        Format::Png => {
            let root = BitMapBackend::new(path, fig.size()).into_drawing_area();
            root.fill(&WHITE).map_err(err).map_err(named)?;
            SEGMENTED.with(|s| s.set(true));
            let drawn = fig.draw(&root);
            SEGMENTED.with(|s| s.set(false));
            drawn.map_err(named)?;
            root.present().map_err(err).map_err(named)
        }
        #[cfg(not(feature = "png"))]
        Format::Png => unreachable!("format_of refuses .png without the feature"),
    }
}

/// The width and height plotters gives `text` at `size`.
pub fn text_size(text: &str, size: f64) -> (i32, i32) {
    fonts();
    let font: FontDesc = (FONT, size).into();
    font.box_size(text)
        .map(|(w, h)| (w as i32, h as i32))
        .unwrap_or((
            (text.chars().count() as f64 * size * 0.6) as i32,
            size as i32,
        ))
}

/// `text` at pixel `(x, y)` of `root` (its top left corner), left-aligned.
pub fn text_at<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: &str,
    (x, y): (i32, i32),
    size: f64,
    colour: RGBColor,
) -> Result<(), String> {
    let style = TextStyle::from((FONT, size).into_font()).color(&colour);
    root.draw(&Text::new(text.to_string(), (x, y), style))
        .map_err(err)
}

/// The figure's title, centred at its top.
pub fn title<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, text: &str) -> Result<(), String> {
    let (w, _) = root.dim_in_pixel();
    let (tw, _) = text_size(text, TITLE);
    text_at(root, text, ((w as i32 - tw) / 2, 10), TITLE, BLACK)
}

/// The height the title takes at the top of a figure.
pub const TITLE_HEIGHT: u32 = 44;

/// One curve: its legend name, colour and points; with `phases`, drawn
/// dashed while rolling, dotted while slipping and solid in flight.
pub struct Line {
    pub name: String,
    pub colour: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub phases: Option<Vec<Phase>>,
    /// A dot at each point too (a sweep's runs).
    pub markers: bool,
}

impl Line {
    pub fn new(name: &str, colour: RGBColor, points: Vec<(f64, f64)>) -> Line {
        Line {
            name: name.to_string(),
            colour,
            points,
            phases: None,
            markers: false,
        }
    }
}

/// A shaded interval of the x axis (a flight), numbered above the axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// The flight's number (1 for the first of the run).
    pub number: usize,
    pub from: f64,
    /// `None`: to the end of the axis (a flight still in the air).
    pub to: Option<f64>,
}

/// A marker on the x axis: a thin vertical line (a lift-off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    pub at: f64,
    pub colour: RGBColor,
}

/// One chart: caption, axis names, curves, and what is shaded.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    pub bands: Vec<Band>,
    pub marks: Vec<Mark>,
    /// The x range shown; `None`: every point's. Points outside it are
    /// not drawn.
    pub x_range: Option<(f64, f64)>,
    /// A note under the caption (e.g. rows left out).
    pub note: Option<String>,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str, lines: Vec<Line>) -> Panel {
        Panel {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            lines,
            bands: Vec::new(),
            marks: Vec::new(),
            x_range: None,
            note: None,
        }
    }
}

/// `lo..hi` widened by 5 % each side (a unit span around a single value),
/// so that no point sits on the frame.
pub fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-0.5, 0.5);
    }
    if hi > lo {
        let pad = (hi - lo) * 0.05;
        (lo - pad, hi + pad)
    } else {
        let pad = (lo.abs() * 0.05)
            .max(1e-9)
            .max(f64::EPSILON * lo.abs() * 4.0);
        (lo - pad, hi + pad)
    }
}

fn span(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    v.filter(|x| x.is_finite()).fold(None, |acc, x| match acc {
        None => Some((x, x)),
        Some((a, b)) => Some((f64::min(a, x), f64::max(b, x))),
    })
}

/// The header above the axes: caption, legend rows, note, flight numbers.
struct Header {
    legend_rows: Vec<Vec<usize>>,
    height: i32,
}

const GAP: i32 = 6;
const SAMPLE: i32 = 26;

fn legend_width(line: &Line) -> i32 {
    SAMPLE + 6 + text_size(&line.name, LEGEND).0 + 18
}

fn header(p: &Panel, width: i32) -> Header {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = i32::MAX;
    for (i, l) in p.lines.iter().enumerate() {
        let w = legend_width(l);
        if used.saturating_add(w) > width {
            rows.push(vec![i]);
            used = w;
        } else {
            rows.last_mut().expect("a row").push(i);
            used += w;
        }
    }
    let line_h = (LEGEND * 1.25) as i32;
    let mut height = GAP + (CAPTION * 1.3) as i32 + rows.len() as i32 * line_h;
    if p.note.is_some() {
        height += line_h;
    }
    if !p.bands.is_empty() {
        height += line_h;
    }
    Header {
        legend_rows: rows,
        height: height + GAP,
    }
}

/// Flight labels laid out on one row: `(text, x)` with no two
/// overlapping; flights too close together share one label ("6–12").
pub fn band_labels(starts: &[(usize, i32)], right: i32) -> Vec<(String, i32)> {
    let text = |a: usize, b: usize| {
        if a == b {
            a.to_string()
        } else {
            format!("{a}–{b}")
        }
    };
    // Groups of consecutive flights: (first, last, x of the first).
    let mut groups: Vec<(usize, usize, i32)> = Vec::new();
    for &(n, x) in starts {
        match groups.last_mut() {
            Some(g) if g.2 + text_size(&text(g.0, g.1), LEGEND).0 + GAP > x => g.1 = n,
            _ => groups.push((n, n, x)),
        }
    }
    // A label past the right end moves left, and joins the one before if
    // it then overlaps it.
    while let Some(&(a, b, x)) = groups.last() {
        let w = text_size(&text(a, b), LEGEND).0;
        if x + w <= right {
            break;
        }
        let x = right - w;
        let k = groups.len();
        if k >= 2 {
            let (pa, pb, px) = groups[k - 2];
            if px + text_size(&text(pa, pb), LEGEND).0 + GAP > x {
                groups.pop();
                groups[k - 2].1 = b;
                continue;
            }
        }
        groups[k - 1].2 = x.max(0);
        break;
    }
    groups
        .into_iter()
        .map(|(a, b, x)| (text(a, b), x))
        .collect()
}

/// Draws `p` into `area` (a cell of `root`).
pub fn draw_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<(), String> {
    let (w, _) = area.dim_in_pixel();
    let (ax, ay) = area.get_base_pixel();
    let h = header(p, w as i32 - 30);
    let in_x = |x: f64| p.x_range.is_none_or(|(a, b)| (a..=b).contains(&x));
    let (x0, x1) = match p.x_range {
        Some(r) => r,
        None => {
            let s = span(p.lines.iter().flat_map(|l| l.points.iter().map(|q| q.0)));
            let (a, b) = s.unwrap_or((0.0, 1.0));
            padded(a, b)
        }
    };
    let (y0, y1) = {
        let s = span(
            p.lines
                .iter()
                .flat_map(|l| l.points.iter().filter(|q| in_x(q.0)).map(|q| q.1)),
        );
        let (a, b) = s.unwrap_or((0.0, 1.0));
        padded(a, b)
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(h.height)
        .margin_left(6)
        .margin_right(24)
        .margin_bottom(6)
        .x_label_area_size(50)
        .y_label_area_size(92)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .x_labels(6)
        .y_labels(6)
        .x_label_style((FONT, TICK))
        .y_label_style((FONT, TICK))
        .axis_desc_style((FONT, AXIS))
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .draw()
        .map_err(err)?;
    let (px, py) = chart.plotting_area().get_pixel_range();
    for b in &p.bands {
        let a = b.from.max(x0);
        let e = b.to.unwrap_or(x1).min(x1);
        if e <= a {
            continue;
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (e, y1)],
                BANDS[b.number % 2].mix(0.45).filled(),
            )))
            .map_err(err)?;
    }
    for m in &p.marks {
        if (x0..=x1).contains(&m.at) {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    [(m.at, y0), (m.at, y1)],
                    m.colour.mix(0.5).stroke_width(1),
                )))
                .map_err(err)?;
        }
    }
    for l in &p.lines {
        draw_line(&mut chart, l, &in_x)?;
    }
    // The frame of the axes (what the figure tests find as the axes).
    root.draw(&Rectangle::new(
        [(px.start, py.start), (px.end - 1, py.end - 1)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    // The header: caption, legend rows, note, flight numbers.
    let left = ax + 10;
    let mut y = ay + GAP;
    text_at(root, &p.title, (left, y), CAPTION, BLACK)?;
    y += (CAPTION * 1.3) as i32;
    let line_h = (LEGEND * 1.25) as i32;
    for row in &h.legend_rows {
        let mut x = left;
        for &i in row {
            let l = &p.lines[i];
            let mid = y + line_h / 2 - 1;
            root.draw(&PathElement::new(
                vec![(x, mid), (x + SAMPLE, mid)],
                l.colour.stroke_width(3),
            ))
            .map_err(err)?;
            text_at(root, &l.name, (x + SAMPLE + 6, y), LEGEND, BLACK)?;
            x += legend_width(l);
        }
        y += line_h;
    }
    if let Some(n) = &p.note {
        text_at(root, n, (left, y), LEGEND, VERMILION)?;
        y += line_h;
    }
    if !p.bands.is_empty() {
        let starts: Vec<(usize, i32)> = p
            .bands
            .iter()
            .filter(|b| b.to.unwrap_or(x1) > x0 && b.from < x1)
            .map(|b| (b.number, chart.backend_coord(&(b.from.max(x0), y1)).0))
            .collect();
        for (t, x) in band_labels(&starts, px.end) {
            text_at(root, &t, (x, y), LEGEND, RGBColor(150, 80, 0))?;
        }
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A curve, in runs of one phase (dashed rolling, dotted slipping, solid
/// flight), only its points inside the x range.
fn draw_line<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    l: &Line,
    in_x: &dyn Fn(f64) -> bool,
) -> Result<(), String> {
    let style = l.colour.stroke_width(2);
    let keep: Vec<usize> = (0..l.points.len())
        .filter(|&i| in_x(l.points[i].0) && l.points[i].1.is_finite())
        .collect();
    let phase = |i: usize| l.phases.as_ref().map_or(Phase::Flight, |p| p[i]);
    let mut start = 0;
    while start < keep.len() {
        let ph = phase(keep[start]);
        let mut end = start + 1;
        while end < keep.len() && phase(keep[end]) == ph && keep[end] == keep[end - 1] + 1 {
            end += 1;
        }
        // Overlap by one point so the runs join up (when contiguous).
        let last = if end < keep.len() && keep[end] == keep[end - 1] + 1 {
            end + 1
        } else {
            end
        };
        // Points that fall on the pixel of the one before add nothing, and
        // a zero-length segment is what makes plotters' bitmap backend
        // draw a wide line with spikes (its joins divide by the length).
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(last - start);
        let mut at = None;
        for &i in &keep[start..last] {
            let px = chart.backend_coord(&l.points[i]);
            if at != Some(px) {
                pts.push(l.points[i]);
                at = Some(px);
            }
        }
        match ph {
            Phase::Flight if SEGMENTED.with(|s| s.get()) => {
                chart
                    .draw_series(
                        pts.windows(2)
                            .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                    )
                    .map_err(err)?;
            }
            Phase::Flight => {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?;
            }
            Phase::Rolling => {
                chart
                    .draw_series(DashedLineSeries::new(pts, 7, 4, style))
                    .map_err(err)?;
            }
            Phase::Slipping => {
                chart
                    .draw_series(DashedLineSeries::new(pts, 2, 3, style))
                    .map_err(err)?;
            }
        }
        start = end;
    }
    if l.markers {
        chart
            .draw_series(
                keep.iter()
                    .map(|&i| Circle::new(l.points[i], 4, l.colour.filled())),
            )
            .map_err(err)?;
    }
    Ok(())
}

/// The cells of a figure below its title: `rows` × `cols`.
pub fn cells<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: usize,
    cols: usize,
) -> Vec<DrawingArea<DB, Shift>> {
    let (_, below) = root.split_vertically(TITLE_HEIGHT);
    below.split_evenly((rows, cols))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_name_chooses_the_format() {
        assert_eq!(format_of("--plot", Path::new("a.svg")), Ok(Format::Svg));
        assert_eq!(format_of("--plot", Path::new("a.SVG")), Ok(Format::Svg));
        #[cfg(feature = "png")]
        assert_eq!(format_of("--plot", Path::new("a.png")), Ok(Format::Png));
        for bad in ["a.pdf", "a", "a.svg.txt", "png"] {
            let e = format_of("--plot", Path::new(bad)).unwrap_err();
            assert!(e.contains("--plot") && e.contains(".png or .svg"), "{e}");
        }
        assert_eq!(
            companion(Path::new("d/run.png"), "jumps"),
            Path::new("d/run_jumps.png")
        );
    }

    /// Issue 17: flight numbers printed over each other ("613"); close
    /// flights now share one label and no two labels overlap.
    #[test]
    fn flight_labels_never_overlap() {
        // Flights 6 to 12 within a few pixels, 1 to 5 apart, 13 and 14 at
        // the right end.
        let mut starts: Vec<(usize, i32)> = (1..=5).map(|n| (n, 40 * n as i32)).collect();
        starts.extend((6..=12).map(|n| (n, 300 + n as i32)));
        starts.extend([(13, 596), (14, 598)]);
        let labels = band_labels(&starts, 600);
        for w in labels.windows(2) {
            let (a, xa) = &w[0];
            let (_, xb) = &w[1];
            assert!(
                xa + text_size(a, LEGEND).0 <= *xb,
                "{labels:?}: {a} at {xa} runs into the next at {xb}"
            );
        }
        let (last, x) = labels.last().unwrap();
        assert!(x + text_size(last, LEGEND).0 <= 600, "{labels:?}");
        let texts: Vec<&str> = labels.iter().map(|(t, _)| t.as_str()).collect();
        assert_eq!(&texts[..5], ["1", "2", "3", "4", "5"], "{labels:?}");
        assert!(texts.contains(&"6–12"), "{labels:?}");
        // Every flight is named by one label.
        let mut named = Vec::new();
        for t in &texts {
            let (a, b): (usize, usize) = match t.split_once('–') {
                Some((a, b)) => (a.parse().unwrap(), b.parse().unwrap()),
                None => (t.parse().unwrap(), t.parse().unwrap()),
            };
            named.extend(a..=b);
        }
        assert_eq!(named, (1..=14).collect::<Vec<_>>());
    }
}
