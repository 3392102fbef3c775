//! Reference profiles for `psi_dot` (rad/s): the paper's two, a user's table,
//! or the value of an input. Each is piecewise linear; the integrator asks for
//! the segment that holds on `[t, next breakpoint)` so that a step never sees
//! the other side of a jump or a kink.

use std::fmt;

/// `psi_dot_ref(t) = a + b t` on one segment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segment {
    pub a: f64,
    pub b: f64,
}

impl Segment {
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.a + self.b * t
    }
}

/// The built-in profiles of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Profile {
    /// `−2t` for `t < 5`, `−40` for `5 ≤ t < 5.2`, `200` afterwards.
    VerticalJump,
    /// `−6.22t` for `t < 3.75`, `−150` for `3.75 ≤ t < 4.75`, `0` afterwards.
    HorizontalJump,
}

/// Where `psi_dot_ref` comes from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Reference {
    /// The `psi_dot_ref` input, held over each communication interval.
    Input,
    Profile(Profile),
    Table(Table),
}

impl Reference {
    /// The segment valid from `t` (inclusive) and the next breakpoint strictly
    /// after `t` (`f64::INFINITY` if none). `input` is the held input value.
    pub fn segment(&self, t: f64, input: f64) -> (Segment, f64) {
        let c = |v: f64| Segment { a: v, b: 0.0 };
        match self {
            Reference::Input => (c(input), f64::INFINITY),
            Reference::Profile(Profile::VerticalJump) => {
                if t < 5.0 {
                    (Segment { a: 0.0, b: -2.0 }, 5.0)
                } else if t < 5.2 {
                    (c(-40.0), 5.2)
                } else {
                    (c(200.0), f64::INFINITY)
                }
            }
            Reference::Profile(Profile::HorizontalJump) => {
                if t < 3.75 {
                    (Segment { a: 0.0, b: -6.22 }, 3.75)
                } else if t < 4.75 {
                    (c(-150.0), 4.75)
                } else {
                    (c(0.0), f64::INFINITY)
                }
            }
            Reference::Table(tab) => tab.segment(t),
        }
    }

    /// `psi_dot_ref` at `t` (right-continuous at steps).
    pub fn value(&self, t: f64, input: f64) -> f64 {
        self.segment(t, input).0.at(t)
    }
}

/// A user's profile: rows of `(time, psi_dot_ref)`, linear between rows, held
/// before the first and after the last. Two rows with the same time make a
/// step; the value at that time is the later row's. Every row time is a
/// breakpoint (a step or a kink).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table {
    rows: Vec<(f64, f64)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TableError {
    /// 1-based line in the source, 0 if not from a file.
    pub line: usize,
    pub reason: String,
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "line {}: {}", self.line, self.reason)
        } else {
            write!(f, "{}", self.reason)
        }
    }
}

impl std::error::Error for TableError {}

/// The largest |value| a table may hold (rad/s): the optimiser's
/// `--psi-dot-max` ceiling. No motor turns a pendulum that fast; beyond it
/// a reference only saturates the controller, and far beyond it (1e10) the
/// dynamics become too stiff to integrate, so such a value is a typo.
pub const PSI_DOT_REF_MAX: f64 = 1e5;

/// The largest reference file read (bytes), 8 MiB: some 300 000 rows,
/// minutes of a 1 kHz measured reference. The bound keeps `/dev/zero` or a
/// huge file from filling memory (the table also travels in FMU states).
pub const MAX_TABLE_BYTES: u64 = 8 << 20;

/// Column names, not a row: two cells, each starting with a letter (or
/// `_`) and neither parsing as a number (`inf` and `NaN` do).
fn is_header(cols: &[&str]) -> bool {
    cols.len() == 2
        && cols.iter().all(|c| {
            c.parse::<f64>().is_err()
                && c.chars()
                    .next()
                    .is_some_and(|ch| ch.is_alphabetic() || ch == '_')
        })
}

fn io_error(reason: String) -> TableError {
    TableError { line: 0, reason }
}

impl Table {
    /// Reads and parses a table file (the error does not name the path: the
    /// caller does). Only a regular file of at most [`MAX_TABLE_BYTES`] is
    /// read: it is opened non-blocking and checked on the open descriptor,
    /// so a FIFO (whose open would wait for a writer) or a device is
    /// refused at once, and no check-then-open race lets one through.
    pub fn read_file(path: &std::path::Path) -> Result<Table, TableError> {
        let text = crate::text_file::read_regular(path, MAX_TABLE_BYTES, "a reference table")
            .map_err(io_error)?;
        Table::parse_csv(&text)
    }

    /// Builds a table from rows; times must be finite and non-decreasing, with
    /// at most two rows at one time.
    pub fn new(rows: Vec<(f64, f64)>) -> Result<Table, TableError> {
        Self::check(&rows, &[])?;
        Ok(Table { rows })
    }

    fn check(rows: &[(f64, f64)], lines: &[usize]) -> Result<(), TableError> {
        let line = |i: usize| lines.get(i).copied().unwrap_or(0);
        if rows.is_empty() {
            return Err(TableError {
                line: 0,
                reason: "the reference table has no rows".into(),
            });
        }
        for (i, &(t, v)) in rows.iter().enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(TableError {
                    line: line(i),
                    reason: format!("time and value must be finite, got {t}, {v}"),
                });
            }
            if i > 0 && t < rows[i - 1].0 {
                return Err(TableError {
                    line: line(i),
                    reason: format!("time {t} is before the previous row's {}", rows[i - 1].0),
                });
            }
            if i > 1 && t == rows[i - 1].0 && t == rows[i - 2].0 {
                return Err(TableError {
                    line: line(i),
                    reason: format!("time {t} appears more than twice"),
                });
            }
            if v.abs() > PSI_DOT_REF_MAX {
                return Err(TableError {
                    line: line(i),
                    reason: format!(
                        "psi_dot_ref {v} is outside the table's range of ±{PSI_DOT_REF_MAX:e} rad/s"
                    ),
                });
            }
            // The piece from the previous row, as `segment` computes it: its
            // slope and its values at both ends must be finite (rows close
            // in time with values far apart overflow the slope).
            if i > 0 && t > rows[i - 1].0 {
                let (t0, v0) = rows[i - 1];
                let b = (v - v0) / (t - t0);
                let a = v0 - b * t0;
                if !(b.is_finite() && (a + b * t0).is_finite() && (a + b * t).is_finite()) {
                    return Err(TableError {
                        line: line(i),
                        reason: format!(
                            "the slope from the previous row ({t0}, {v0}) to ({t}, {v}) overflows: \
                             rows too close in time for their values (use one time twice for a step)"
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Parses CSV text: two numeric columns `time,psi_dot_ref`; blank lines
    /// and lines starting with `#` are skipped; the first other line may be
    /// a header: two names, each starting with a letter and neither a
    /// number (`time,psi_dot_ref`). Any other line that is not two numbers
    /// is an error naming it, the first included: a first row with a typo
    /// (`0,2O`, `0.5.1,3`) is a bad row, not a header that drops it.
    pub fn parse_csv(text: &str) -> Result<Table, TableError> {
        let mut rows = Vec::new();
        let mut lines = Vec::new();
        let mut first = true;
        for (i, raw) in text.lines().enumerate() {
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let may_be_header = std::mem::replace(&mut first, false);
            let cols: Vec<&str> = l.split(',').map(str::trim).collect();
            let nums: Result<Vec<f64>, _> = cols.iter().map(|c| c.parse::<f64>()).collect();
            match nums {
                Ok(v) if v.len() == 2 => {
                    rows.push((v[0], v[1]));
                    lines.push(i + 1);
                }
                Ok(v) => {
                    return Err(TableError {
                        line: i + 1,
                        reason: format!(
                            "expected 2 columns (time, psi_dot_ref), found {}",
                            v.len()
                        ),
                    })
                }
                Err(_) if may_be_header && is_header(&cols) => {}
                Err(_) => {
                    return Err(TableError {
                        line: i + 1,
                        reason: format!(
                            "not two numbers: `{l}` (only the first line may be a header)"
                        ),
                    })
                }
            }
        }
        Self::check(&rows, &lines)?;
        Ok(Table { rows })
    }

    pub fn rows(&self) -> &[(f64, f64)] {
        &self.rows
    }

    fn segment(&self, t: f64) -> (Segment, f64) {
        let r = &self.rows;
        // First row with time > t.
        let k = r.partition_point(|&(tr, _)| tr <= t);
        let c = |v: f64| Segment { a: v, b: 0.0 };
        if k == 0 {
            return (c(r[0].1), r[0].0);
        }
        if k == r.len() {
            return (c(r[k - 1].1), f64::INFINITY);
        }
        let (t0, v0) = r[k - 1];
        let (t1, v1) = r[k];
        // t0 <= t < t1, so t1 > t0: a proper linear piece.
        let b = (v1 - v0) / (t1 - t0);
        (Segment { a: v0 - b * t0, b }, t1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertical_jump_matches_the_paper() {
        let r = Reference::Profile(Profile::VerticalJump);
        assert_eq!(r.value(1.0, 0.0), -2.0);
        assert_eq!(r.value(4.999, 0.0), -2.0 * 4.999);
        assert_eq!(r.value(5.0, 0.0), -40.0);
        assert_eq!(r.value(5.2, 0.0), 200.0);
        assert_eq!(r.segment(0.0, 0.0).1, 5.0);
        assert_eq!(r.segment(5.0, 0.0).1, 5.2);
        assert_eq!(r.segment(5.2, 0.0).1, f64::INFINITY);
    }

    #[test]
    fn table_interpolates_and_steps() {
        let t = Table::parse_csv("time,psi_dot_ref\n0,0\n1,10\n1,-5\n# c\n\n3,-5\n").unwrap();
        let r = Reference::Table(t);
        assert_eq!(r.value(-1.0, 0.0), 0.0);
        assert!((r.value(0.5, 0.0) - 5.0).abs() < 1e-12);
        assert_eq!(r.value(1.0, 0.0), -5.0);
        assert_eq!(r.value(10.0, 0.0), -5.0);
        assert_eq!(r.segment(0.2, 0.0).1, 1.0);
        assert_eq!(r.segment(1.0, 0.0).1, 3.0);
        assert_eq!(r.segment(-3.0, 0.0).1, 0.0);
    }

    #[test]
    fn bad_tables_say_where() {
        assert_eq!(Table::parse_csv("0,0\n2,1\n1,1\n").unwrap_err().line, 3);
        assert_eq!(Table::parse_csv("0,0\nx,1\n").unwrap_err().line, 2);
        assert_eq!(Table::parse_csv("0,0,1\n").unwrap_err().line, 1);
        assert_eq!(Table::parse_csv("0,0\n1,nan\n").unwrap_err().line, 2);
        assert_eq!(
            Table::parse_csv("0,0\n1,1\n1,2\n1,3\n").unwrap_err().line,
            4
        );
        assert!(Table::parse_csv("t,v\n").is_err());
    }

    /// Red team: finite values whose slope overflows (±1e308 rows 1e-300 s
    /// apart) were accepted at read, and the run failed later. Refused at
    /// read with the line at fault: slopes must be finite and values within
    /// the table's range.
    #[test]
    fn overflowing_slopes_and_values_are_refused_at_read() {
        // The red team's table: its first row is already out of range.
        let e = Table::parse_csv("time,psi_dot_ref\n0,-1e308\n1e-300,1e308\n").unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        let e = Table::parse_csv("0,0\n1,1e300\n").unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        let e = Table::parse_csv("0,0\n1,0\n2,-1e300\n").unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        // Within the range, with a slope that stays finite: accepted, and
        // so is a step (a repeated time), whatever its height.
        let m = PSI_DOT_REF_MAX;
        Table::parse_csv(&format!("0,{}\n1e-300,{m}\n1e-300,-{m}\n", -m)).unwrap();
        // Smallest spacing, largest rise: the slope is still finite.
        let tiny = f64::from_bits(1); // the smallest positive f64
        let e = Table::parse_csv(&format!("0,{}\n{tiny:e},{m}\n", -m)).unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        // The same checks guard a table built from rows (a restored state).
        assert!(Table::new(vec![(0.0, -1e308), (1e-300, 1e308)]).is_err());
    }

    /// Red team: several header lines were accepted, and a bad line before
    /// the data was taken for a header and reported as "no rows".
    #[test]
    fn one_optional_header_and_every_other_text_line_is_named() {
        let e = Table::parse_csv("time,psi_dot_ref\nx,y\n0,0\n1,1\n").unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        let e = Table::parse_csv("t,v\nbad,line\n").unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        assert!(!e.reason.contains("no rows"), "{e}");
        // Comments and blank lines before the header do not count.
        Table::parse_csv("# made by hand\n\ntime,psi_dot_ref\n0,0\n1,1\n").unwrap();
        let e = Table::parse_csv("0,0\n1,1\ntime,psi_dot_ref\n").unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        // Issue 17: a typo in the first data row made it a header, and the
        // table silently lost its first row.
        for bad in [
            "0,2O\n1,1\n",
            "0.5.1,3\n1,1\n",
            "O.1,20\n1,1\n",
            "0,x\n1,1\n",
        ] {
            let e = Table::parse_csv(bad).unwrap_err();
            assert_eq!(e.line, 1, "{bad:?}: {e}");
        }
        let e = Table::parse_csv("# comment\n\n0,2O\n1,1\n").unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        Table::parse_csv("t (s),psi_dot_ref (rad/s)\n0,0\n1,1\n").unwrap();
        // Only a header: no rows, said as such.
        assert!(Table::parse_csv("time,psi_dot_ref\n")
            .unwrap_err()
            .reason
            .contains("no rows"));
    }

    /// Red team: a FIFO as the reference file blocked forever, /dev/zero
    /// read forever. Only regular files up to [`MAX_TABLE_BYTES`] are read.
    #[test]
    fn only_regular_files_of_bounded_size_are_read() {
        let dir = std::env::temp_dir().join(format!("wb-ref-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("fifo.csv");
        let _ = std::fs::remove_file(&fifo);
        let ok = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(ok.success());
        // On a thread, so that a regression hangs the thread, not the test.
        let (tx, rx) = std::sync::mpsc::channel();
        for p in [fifo.clone(), "/dev/zero".into(), dir.clone()] {
            let tx = tx.clone();
            std::thread::spawn(move || {
                let r = Table::read_file(&p);
                let _ = tx.send((p, r));
            });
        }
        for _ in 0..3 {
            let (p, r) = rx
                .recv_timeout(std::time::Duration::from_secs(20))
                .expect("read_file returns");
            let e = r.unwrap_err();
            assert!(
                e.reason.contains("not a regular file"),
                "{}: {e}",
                p.display()
            );
        }
        let big = dir.join("big.csv");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(MAX_TABLE_BYTES + 1).unwrap(); // sparse: no disk used
        let e = Table::read_file(&big).unwrap_err();
        assert!(e.reason.contains("larger than"), "{e}");
        let good = dir.join("good.csv");
        std::fs::write(&good, "time,psi_dot_ref\n0,0\n1,5\n").unwrap();
        assert_eq!(
            Table::read_file(&good).unwrap().rows(),
            &[(0.0, 0.0), (1.0, 5.0)]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
