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

impl Table {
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
        }
        Ok(())
    }

    /// Parses CSV text: two numeric columns `time,psi_dot_ref`; an optional
    /// non-numeric header line; blank lines and lines starting with `#` are
    /// skipped.
    pub fn parse_csv(text: &str) -> Result<Table, TableError> {
        let mut rows = Vec::new();
        let mut lines = Vec::new();
        let mut seen_data = false;
        for (i, raw) in text.lines().enumerate() {
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let cols: Vec<&str> = l.split(',').map(str::trim).collect();
            let nums: Result<Vec<f64>, _> = cols.iter().map(|c| c.parse::<f64>()).collect();
            match nums {
                Ok(v) if v.len() == 2 => {
                    rows.push((v[0], v[1]));
                    lines.push(i + 1);
                    seen_data = true;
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
                Err(_) if !seen_data && rows.is_empty() && cols.len() == 2 => {} // header
                Err(_) => {
                    return Err(TableError {
                        line: i + 1,
                        reason: format!("not two numbers: `{l}`"),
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
}
