//! Every kind of figure the commands draw is fit for a report (issue 17):
//! rendered as SVG and read back, no text is smaller than 9 pt (12 px at
//! 100 %), no two texts overlap (the flight numbers overprinted), no text
//! lies on the axes (where a legend would hide data), every curve and
//! marker lies inside its axes, and a heat map has a colour bar that names
//! its unit. The kinds: the paper's panels, the jumps' zoom, a sweep's
//! line, its heat map and its Latin-hypercube points, and compare's plot.
//!
//! `WHEELBOT_CLI=<path>` draws them with another build (an older one, to
//! see them fail).

use quick_xml::events::Event;
use quick_xml::{Reader, XmlVersion};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn wheelbot(args: &[&str]) {
    let exe = std::env::var_os("WHEELBOT_CLI")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_wheelbot")));
    let o = Command::new(exe).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Box2 {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Box2 {
    fn overlaps(&self, o: &Box2, slack: f64) -> bool {
        self.x0 + slack < o.x1
            && o.x0 + slack < self.x1
            && self.y0 + slack < o.y1
            && o.y0 + slack < self.y1
    }
    fn contains(&self, (x, y): (f64, f64), slack: f64) -> bool {
        x >= self.x0 - slack && x <= self.x1 + slack && y >= self.y0 - slack && y <= self.y1 + slack
    }
    fn inside(&self, o: &Box2, slack: f64) -> bool {
        self.x0 >= o.x0 - slack
            && self.x1 <= o.x1 + slack
            && self.y0 >= o.y0 - slack
            && self.y1 <= o.y1 + slack
    }
}

#[derive(Debug)]
struct Text {
    text: String,
    size: f64,
    bbox: Box2,
}

#[derive(Debug, Default)]
struct Svg {
    texts: Vec<Text>,
    /// Unfilled black rectangles: the frames of the axes.
    frames: Vec<Box2>,
    /// Filled rectangles, with their fill.
    fills: Vec<(Box2, String)>,
    /// Polylines: stroke colour and points.
    lines: Vec<(String, Vec<(f64, f64)>)>,
    /// Circles: centre and radius.
    circles: Vec<((f64, f64), f64)>,
}

fn num(a: &HashMap<String, String>, k: &str) -> f64 {
    a.get(k)
        .unwrap_or_else(|| panic!("no {k} in {a:?}"))
        .trim_end_matches("px")
        .parse()
        .unwrap_or_else(|_| panic!("{k} in {a:?}"))
}

/// The box of a text as it is drawn: its width as plotters measures it
/// with the figure's font, one em high, placed by its anchor and turned by
/// its rotation.
fn text_box(a: &HashMap<String, String>, text: &str) -> (f64, Box2) {
    let (x, y, size) = (num(a, "x"), num(a, "y"), num(a, "font-size"));
    // plotters writes font-size = its size / 1.24.
    let (w, _) = wheelbot::cli::figure::text_size(text, size * 1.24);
    let w = w as f64;
    let (l, r) = match a.get("text-anchor").map(String::as_str) {
        Some("end") => (-w, 0.0),
        Some("middle") => (-w / 2.0, w / 2.0),
        _ => (0.0, w),
    };
    let (t, b) = match a.get("dy").map(String::as_str) {
        Some("0.76em") => (0.0, size),
        Some("-0.5ex") => (-size, 0.0),
        _ => (-size / 2.0, size / 2.0),
    };
    let b2 = match a.get("transform") {
        Some(tr) if tr.starts_with("rotate(270") => Box2 {
            x0: x + t,
            x1: x + b,
            y0: y - r,
            y1: y - l,
        },
        Some(tr) if tr.starts_with("rotate(90") => Box2 {
            x0: x - b,
            x1: x - t,
            y0: y + l,
            y1: y + r,
        },
        Some(tr) => panic!("a transform not handled: {tr}"),
        None => Box2 {
            x0: x + l,
            x1: x + r,
            y0: y + t,
            y1: y + b,
        },
    };
    (size, b2)
}

fn read_svg(path: &Path) -> Svg {
    let xml = std::fs::read_to_string(path).unwrap();
    let mut r = Reader::from_str(&xml);
    let mut svg = Svg::default();
    let mut open_text: Option<(HashMap<String, String>, String)> = None;
    loop {
        match r.read_event().expect("well-formed SVG") {
            Event::Start(e) | Event::Empty(e) => {
                let name = e.name().into_inner().to_string();
                let a: HashMap<String, String> = e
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
                if a.get("opacity").is_some_and(|o| o == "0") {
                    continue;
                }
                match name.as_str() {
                    "text" => open_text = Some((a, String::new())),
                    "rect" => {
                        let b = Box2 {
                            x0: num(&a, "x"),
                            y0: num(&a, "y"),
                            x1: num(&a, "x") + num(&a, "width"),
                            y1: num(&a, "y") + num(&a, "height"),
                        };
                        match (
                            a["fill"].as_str(),
                            a["stroke"].to_ascii_uppercase().as_str(),
                        ) {
                            ("none", "#000000") => svg.frames.push(b),
                            ("none", _) => {}
                            (fill, _) => svg.fills.push((b, fill.to_string())),
                        }
                    }
                    "polyline" => {
                        let pts = a["points"]
                            .split_whitespace()
                            .map(|p| {
                                let (x, y) = p.split_once(',').unwrap();
                                (x.parse().unwrap(), y.parse().unwrap())
                            })
                            .collect();
                        svg.lines.push((a["stroke"].to_ascii_uppercase(), pts));
                    }
                    "circle" => svg
                        .circles
                        .push(((num(&a, "cx"), num(&a, "cy")), num(&a, "r"))),
                    _ => {}
                }
            }
            Event::Text(t) => {
                if let Some((_, s)) = open_text.as_mut() {
                    s.push_str(&t.xml10_content());
                }
            }
            Event::GeneralRef(r) => {
                if let Some((_, s)) = open_text.as_mut() {
                    s.push(match &*r.into_inner() {
                        "amp" => '&',
                        "lt" => '<',
                        "gt" => '>',
                        "quot" => '"',
                        "apos" => '\'',
                        other => panic!("an entity &{other}; in a text"),
                    });
                }
            }
            Event::End(e) if e.name().into_inner() == "text" => {
                if let Some((a, s)) = open_text.take() {
                    let s = s.trim().to_string();
                    let (size, bbox) = text_box(&a, &s);
                    svg.texts.push(Text {
                        text: s,
                        size,
                        bbox,
                    });
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    svg
}

/// What every figure must show; returns the figure for further checks.
fn check(path: &Path) -> Svg {
    let svg = read_svg(path);
    let name = path.display();
    assert!(
        !svg.texts.is_empty() && !svg.frames.is_empty(),
        "{name}: texts and axes"
    );
    for t in &svg.texts {
        // 9 pt at 96 px per inch is 12 px.
        assert!(
            t.size >= 12.0,
            "{name}: `{}` at {} px, under 9 pt",
            t.text,
            t.size
        );
    }
    for (i, a) in svg.texts.iter().enumerate() {
        for b in &svg.texts[i + 1..] {
            assert!(
                !a.bbox.overlaps(&b.bbox, 0.5),
                "{name}: `{}` {:?} and `{}` {:?} overlap",
                a.text,
                a.bbox,
                b.text,
                b.bbox
            );
        }
        for f in &svg.frames {
            let interior = Box2 {
                x0: f.x0 + 1.0,
                y0: f.y0 + 1.0,
                x1: f.x1 - 1.0,
                y1: f.y1 - 1.0,
            };
            assert!(
                !a.bbox.overlaps(&interior, 0.5),
                "{name}: `{}` lies on the axes {f:?}: it would hide data",
                a.text
            );
        }
    }
    // Curves: black ones are the axes and ticks; every coloured one lies
    // inside one frame, or is a legend's sample (a short level stroke
    // outside every frame).
    let mut curves = 0;
    for (stroke, pts) in &svg.lines {
        if stroke == "#000000" || pts.is_empty() {
            continue;
        }
        let sample = pts.len() == 2
            && pts[0].1 == pts[1].1
            && (pts[1].0 - pts[0].0).abs() <= 30.0
            && !svg.frames.iter().any(|f| f.contains(pts[0], 0.0));
        if sample {
            continue;
        }
        curves += 1;
        let frame = svg
            .frames
            .iter()
            .find(|f| f.contains(pts[0], 1.5))
            .unwrap_or_else(|| {
                panic!(
                    "{name}: a {stroke} curve starts outside the axes at {:?}",
                    pts[0]
                )
            });
        for p in pts {
            assert!(
                frame.contains(*p, 1.5),
                "{name}: a {stroke} curve leaves its axes {frame:?} at {p:?}"
            );
        }
    }
    assert!(
        curves > 0 || !svg.circles.is_empty() || svg.fills.len() > 5,
        "{name}: data drawn"
    );
    for &(c, r) in &svg.circles {
        let b = Box2 {
            x0: c.0 - r,
            y0: c.1 - r,
            x1: c.0 + r,
            y1: c.1 + r,
        };
        assert!(
            svg.frames.iter().any(|f| b.inside(f, 1.0)),
            "{name}: a marker at {c:?} is clipped by its axes"
        );
    }
    svg
}

/// A heat map's colour bar: a frame filled by a stack of colour slices,
/// with the figure's name and unit beside it.
fn check_colour_bar(svg: &Svg, figure: &str, unit: &str, name: &str) {
    let bar = svg
        .frames
        .iter()
        .find(|f| {
            svg.fills.iter().filter(|(b, _)| b.inside(f, 1.0)).count() >= 50
                && f.y1 - f.y0 > 3.0 * (f.x1 - f.x0)
        })
        .unwrap_or_else(|| panic!("{name}: no colour bar"));
    let colours: std::collections::HashSet<&str> = svg
        .fills
        .iter()
        .filter(|(b, _)| b.inside(bar, 1.0))
        .map(|(_, c)| c.as_str())
        .collect();
    assert!(
        colours.len() >= 20,
        "{name}: the bar shades through its colours"
    );
    let label = format!("{figure} ({unit})");
    let t = svg
        .texts
        .iter()
        .find(|t| t.text == label)
        .unwrap_or_else(|| panic!("{name}: no `{label}` by the bar"));
    assert!(t.bbox.x0 >= bar.x1, "{name}: the unit is beside the bar");
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn the_paper_figure_and_its_zoom_of_the_full_vertical_jump() {
    // 14 flights, flights 6 to 12 within 8 ms: what overprinted "613".
    let d = tmp();
    let p = d.path().join("vj.svg");
    wheelbot(&["simulate", "--plot", &s(&p)]);
    let fig = check(&p);
    assert_eq!(fig.frames.len(), 8, "eight panels");
    let zoom = check(&d.path().join("vj_jumps.svg"));
    assert_eq!(zoom.frames.len(), 8);
    // Every flight is numbered, alone or in a group ("6–12").
    let labels: Vec<&str> = zoom.texts.iter().map(|t| t.text.as_str()).collect();
    for n in ["1", "2", "3", "4", "5"] {
        assert!(labels.contains(&n), "flight {n} numbered: {labels:?}");
    }
    assert!(
        labels.iter().any(|l| l.contains('–')),
        "close flights grouped: {labels:?}"
    );
}

#[test]
fn the_paper_figure_of_the_papers_model() {
    let d = tmp();
    let p = d.path().join("paper.svg");
    wheelbot(&["simulate", "--set", "contact_model=0", "--plot", &s(&p)]);
    check(&p);
    check(&d.path().join("paper_jumps.svg"));
}

#[test]
fn a_sweep_over_one_parameter_is_a_line_with_every_run_inside_the_axes() {
    let d = tmp();
    let p = d.path().join("line.svg");
    wheelbot(&[
        "sweep",
        "--vary",
        "mu=0.2:1.0:5",
        "--t-end",
        "6",
        "--out",
        &s(&d.path().join("l.csv")),
        "--plot",
        &s(&p),
    ]);
    let svg = check(&p);
    // The ends of the varied range are runs too: their markers are not
    // cut by the frame.
    assert_eq!(svg.circles.len(), 5, "one marker per run");
}

#[test]
fn a_grid_sweep_is_a_heat_map_with_a_colour_bar_and_its_unit() {
    let d = tmp();
    let p = d.path().join("map.svg");
    wheelbot(&[
        "sweep",
        "--vary",
        "mu=0.2:1.0:4",
        "--vary",
        "m_p=0.10:0.15:3",
        "--t-end",
        "6",
        "--out",
        &s(&d.path().join("m.csv")),
        "--plot",
        &s(&p),
        "--figure",
        "max_apex_body_lengths",
    ]);
    let svg = check(&p);
    check_colour_bar(&svg, "max_apex_body_lengths", "body lengths", "heat map");
    let map = svg
        .frames
        .iter()
        .max_by(|a, b| (a.x1 - a.x0).total_cmp(&(b.x1 - b.x0)))
        .unwrap();
    let cells = svg.fills.iter().filter(|(b, _)| b.inside(map, 1.0)).count();
    assert_eq!(cells, 12, "one cell per run, inside the map");
}

#[test]
fn a_latin_hypercube_is_coloured_points_with_a_colour_bar() {
    let d = tmp();
    let p = d.path().join("lhs.svg");
    wheelbot(&[
        "sweep",
        "--vary",
        "mu=0.2:1.0",
        "--vary",
        "e_n=0.2:0.8",
        "--lhs",
        "12",
        "--t-end",
        "6",
        "--out",
        &s(&d.path().join("h.csv")),
        "--plot",
        &s(&p),
        "--figure",
        "liftoff_time",
    ]);
    let svg = check(&p);
    assert_eq!(svg.circles.len(), 12, "one point per sample");
    check_colour_bar(&svg, "liftoff_time", "s", "hypercube");
}

#[test]
fn the_compare_figure() {
    // A simulation of the driver's loop compared with itself: its CSV has
    // every column a HIL run's has.
    let d = tmp();
    let csv = d.path().join("run.csv");
    wheelbot(&[
        "simulate",
        "--set",
        "control_mode=2",
        "--t-end",
        "6",
        "--dt",
        "0.005",
        "--out",
        &s(&csv),
    ]);
    // A HIL run has grid rows only: the event rows go (an impact changes
    // psi_dot at once, two rows at one time).
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let event = header.split(',').position(|c| c == "event").unwrap();
    let grid: Vec<&str> = std::iter::once(header)
        .chain(lines.filter(|l| l.split(',').nth(event).is_some_and(str::is_empty)))
        .collect();
    std::fs::write(&csv, grid.join("\n") + "\n").unwrap();
    let p: PathBuf = d.path().join("cmp.svg");
    wheelbot(&["compare", "--hil", &s(&csv), "--plot", &s(&p)]);
    let svg = check(&p);
    assert_eq!(svg.frames.len(), 4, "four panels");
}

/// The PNG of a figure, checked against its SVG's geometry: every pixel
/// in a curve's colour lies inside the axes, or in a legend's sample
/// (plotters' bitmap backend once drew stray lines above the axes).
fn check_png_against_svg(svg_path: &Path, png_path: &Path) {
    let svg = read_svg(svg_path);
    let samples: Vec<Box2> = svg
        .lines
        .iter()
        .filter(|(_, p)| {
            p.len() == 2 && p[0].1 == p[1].1 && !svg.frames.iter().any(|f| f.contains(p[0], 0.0))
        })
        .map(|(_, p)| Box2 {
            x0: p[0].0.min(p[1].0) - 3.0,
            x1: p[0].0.max(p[1].0) + 3.0,
            y0: p[0].1 - 3.0,
            y1: p[0].1 + 3.0,
        })
        .collect();
    let colours: std::collections::HashSet<[u8; 3]> = svg
        .lines
        .iter()
        .filter(|(c, _)| c != "#000000" && c.len() == 7)
        .map(|(c, _)| {
            let h = |i: usize| u8::from_str_radix(&c[i..i + 2], 16).unwrap();
            [h(1), h(3), h(5)]
        })
        // A grey is also what the edge of black text is, drawn smooth.
        .filter(|c| !(c[0] == c[1] && c[1] == c[2]))
        .collect();
    assert!(!colours.is_empty());
    let img = image::open(png_path).unwrap().to_rgb8();
    let mut stray = Vec::new();
    for (x, y, p) in img.enumerate_pixels() {
        if !colours.contains(&p.0) {
            continue;
        }
        let at = (x as f64, y as f64);
        if !svg.frames.iter().any(|f| f.contains(at, 2.0))
            && !samples.iter().any(|s| s.contains(at, 0.0))
        {
            stray.push((x, y));
        }
    }
    assert!(
        stray.is_empty(),
        "{}: {} pixels of a curve's colour outside the axes, e.g. {:?}",
        png_path.display(),
        stray.len(),
        &stray[..stray.len().min(5)]
    );
}

#[test]
fn a_png_draws_the_same_figure_with_nothing_outside_the_axes() {
    let d = tmp();
    for ext in ["svg", "png"] {
        wheelbot(&[
            "simulate",
            "--plot",
            &s(&d.path().join(format!("vj.{ext}"))),
        ]);
    }
    check_png_against_svg(&d.path().join("vj.svg"), &d.path().join("vj.png"));
    check_png_against_svg(
        &d.path().join("vj_jumps.svg"),
        &d.path().join("vj_jumps.png"),
    );
    // The compare figure of a HIL run on the emulated driver
    // (`hil-run --interface emulated --step 0.005 --csv`): its psi_dot
    // doubles back on itself within a pixel, where plotters' bitmap
    // backend drew a stray line above the axes.
    let csv = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hil-emulated-200hz.csv");
    for ext in ["svg", "png"] {
        let p = d.path().join(format!("cmp.{ext}"));
        wheelbot(&[
            "compare",
            "--hil",
            &s(&csv),
            "--set",
            "vel_limit=521553",
            "--plot",
            &s(&p),
        ]);
    }
    check_png_against_svg(&d.path().join("cmp.svg"), &d.path().join("cmp.png"));
}
