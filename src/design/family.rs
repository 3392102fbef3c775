//! Parametrised `psi_dot` references: the paper's family and a free
//! piecewise-linear table. Every parametrisation ends as a
//! [`Table`](crate::control::Table), the form that `simulate
//! --reference-file` reads, so the optimiser's best is replayed exactly.

use crate::control::Table;

/// The shape of the reference.
#[derive(Debug, Clone, PartialEq)]
pub enum Family {
    /// The paper's profiles: a ramp `rate · t` for `ramp_duration`, then the
    /// pre-swing level for `preswing_duration`, then the jump speed, held.
    /// The jump starts where the pre-swing ends (a separate start would
    /// only hold the pre-swing longer). Parameters, in this order:
    /// `ramp_rate` (rad/s²), `ramp_duration` (s), `preswing_level` (rad/s),
    /// `preswing_duration` (s), `jump_speed` (rad/s).
    Paper,
    /// `knots` values (rad/s) at equally spaced times over `[0, horizon]`,
    /// linear between them, the last held.
    Knots { knots: usize, horizon: f64 },
}

/// A family under a speed limit: every reference value is clamped to
/// `±psi_dot_max` (the clamp is on the reference; the motor's torque limit
/// is the model's `tau_max`).
#[derive(Debug, Clone, PartialEq)]
pub struct Parametrisation {
    pub family: Family,
    pub psi_dot_max: f64,
}

/// The paper's vertical jump in the paper family (−2t until 5 s, −40 until
/// 5.2 s, then 200 rad/s).
pub const PAPER_VERTICAL: [f64; 5] = [-2.0, 5.0, -40.0, 0.2, 200.0];
/// The paper's horizontal jump (−6.22t until 3.75 s, −150 until 4.75 s, then 0).
pub const PAPER_HORIZONTAL: [f64; 5] = [-6.22, 3.75, -150.0, 1.0, 0.0];

/// The fastest `psi_dot` the paper commands (its vertical jump's 200
/// rad/s): the default speed limit, so that the paper's profiles are
/// feasible and an optimiser cannot win by spinning faster than they do.
pub const DEFAULT_PSI_DOT_MAX: f64 = 200.0;

impl Parametrisation {
    pub fn dim(&self) -> usize {
        match self.family {
            Family::Paper => 5,
            Family::Knots { knots, .. } => knots,
        }
    }

    pub fn names(&self) -> Vec<String> {
        match self.family {
            Family::Paper => [
                "ramp_rate",
                "ramp_duration",
                "preswing_level",
                "preswing_duration",
                "jump_speed",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            Family::Knots { knots, .. } => (0..knots).map(|i| format!("knot_{i}")).collect(),
        }
    }

    /// The search box of each parameter. Durations stay positive so that no
    /// three table rows share a time; the paper's values are inside.
    pub fn bounds(&self) -> Vec<(f64, f64)> {
        let v = self.psi_dot_max;
        match self.family {
            Family::Paper => vec![(-20.0, 20.0), (0.1, 6.0), (-v, v), (0.01, 2.0), (-v, v)],
            Family::Knots { knots, .. } => vec![(-v, v); knots],
        }
    }

    /// Knot times of the free table.
    pub fn knot_times(&self) -> Vec<f64> {
        match self.family {
            Family::Paper => Vec::new(),
            Family::Knots { knots, horizon } => (0..knots)
                .map(|i| horizon * i as f64 / (knots.max(2) - 1) as f64)
                .collect(),
        }
    }

    /// A starting point: the paper's vertical jump (sampled at the knots
    /// for the free table), clamped into the box.
    ///
    /// # Panics
    /// Where [`try_start`](Self::try_start) fails.
    pub fn start(&self) -> Vec<f64> {
        self.try_start().expect("a valid speed limit")
    }

    /// [`start`](Self::start), or why the paper's profile makes no table
    /// under this speed limit.
    pub fn try_start(&self) -> Result<Vec<f64>, String> {
        let p = match self.family {
            Family::Paper => PAPER_VERTICAL.to_vec(),
            Family::Knots { .. } => {
                let vj = Parametrisation {
                    family: Family::Paper,
                    psi_dot_max: self.psi_dot_max,
                }
                .try_table(&PAPER_VERTICAL)?;
                let r = crate::control::Reference::Table(vj);
                self.knot_times().iter().map(|&t| r.value(t, 0.0)).collect()
            }
        };
        Ok(self.clamp(&p))
    }

    /// `p` moved into the box.
    pub fn clamp(&self, p: &[f64]) -> Vec<f64> {
        p.iter()
            .zip(self.bounds())
            .map(|(&x, (lo, hi))| x.clamp(lo, hi))
            .collect()
    }

    /// The reference rows of parameters `p` (inside the box), every value
    /// within `±psi_dot_max`.
    pub fn rows(&self, p: &[f64]) -> Vec<(f64, f64)> {
        let vmax = self.psi_dot_max;
        let lim = |v: f64| v.clamp(-vmax, vmax);
        match self.family {
            Family::Paper => {
                let (rate, t1, level, t2, speed) = (p[0], p[1], p[2], p[3], p[4]);
                let mut rows = vec![(0.0, 0.0)];
                let end = rate * t1;
                if end.abs() > vmax {
                    // The ramp reaches the limit before its end: hold it
                    // there (a knot where it hits the limit).
                    rows.push((vmax / rate.abs(), lim(end)));
                }
                rows.push((t1, lim(end)));
                rows.push((t1, lim(level)));
                rows.push((t1 + t2, lim(level)));
                rows.push((t1 + t2, lim(speed)));
                rows
            }
            Family::Knots { .. } => self
                .knot_times()
                .into_iter()
                .zip(p.iter().map(|&v| lim(v)))
                .collect(),
        }
    }

    /// The reference table of parameters `p`.
    ///
    /// # Panics
    /// Where [`try_table`](Self::try_table) fails (never for parameters in
    /// the box of a limit and a horizon the commands accept).
    pub fn table(&self, p: &[f64]) -> Table {
        self.try_table(p).expect("the families make valid tables")
    }

    /// The reference table of parameters `p`, or why it cannot be built
    /// (knots too close in time for the slope between them, a value past
    /// the table's range): an error, never a panic, whatever the family's
    /// numbers.
    pub fn try_table(&self, p: &[f64]) -> Result<Table, String> {
        Table::new(self.rows(p)).map_err(|e| format!("the reference table of {p:?}: {e}"))
    }
}

/// The rows as the CSV that `simulate --reference-file` reads (shortest
/// round-trip float formatting: the file gives back the same table).
pub fn table_csv(rows: &[(f64, f64)]) -> String {
    let mut s = String::from("time,psi_dot_ref\n");
    for (t, v) in rows {
        s.push_str(&format!("{t},{v}\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Profile, Reference};

    #[test]
    fn paper_family_reproduces_the_papers_profiles() {
        let par = Parametrisation {
            family: Family::Paper,
            psi_dot_max: DEFAULT_PSI_DOT_MAX,
        };
        for (p, prof) in [
            (PAPER_VERTICAL, Profile::VerticalJump),
            (PAPER_HORIZONTAL, Profile::HorizontalJump),
        ] {
            let ours = Reference::Table(par.table(&p));
            let theirs = Reference::Profile(prof);
            for i in 0..800 {
                let t = i as f64 * 0.01;
                assert!(
                    (ours.value(t, 0.0) - theirs.value(t, 0.0)).abs() < 1e-12,
                    "{t}"
                );
            }
        }
    }

    #[test]
    fn speed_limit_clamps_the_reference() {
        let par = Parametrisation {
            family: Family::Paper,
            psi_dot_max: 50.0,
        };
        let r = Reference::Table(par.table(&[-20.0, 5.0, -100.0, 0.5, 300.0]));
        for i in 0..800 {
            assert!(r.value(i as f64 * 0.01, 0.0).abs() <= 50.0);
        }
        // The ramp keeps its rate until it meets the limit.
        assert!((r.value(1.0, 0.0) + 20.0).abs() < 1e-12);
        let csv = table_csv(&par.rows(&[-20.0, 5.0, -100.0, 0.5, 300.0]));
        assert_eq!(
            Table::parse_csv(&csv).unwrap(),
            par.table(&[-20.0, 5.0, -100.0, 0.5, 300.0])
        );
    }
}
