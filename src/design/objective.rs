//! What a jump is worth: the figures of the summary's flights (docs/src/cli.md), in body
//! lengths (the hoop's diameter), and a cheap run that computes them and
//! stops as soon as the objective is decided.

use crate::cli::run::{flights, Flight, Row, RunError};
use crate::sim::{Config, EventKind, Phase, Stepper};

/// One figure of merit, in body lengths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Term {
    /// Apex of the first flight.
    FirstApex,
    /// Highest apex of all flights in the run.
    MaxApex,
    /// |distance| of flight `k` (1-based).
    FlightDistance(usize),
    /// |sum of the distances of all landed flights| (net ground covered in
    /// the air).
    TotalDistance,
}

impl Term {
    pub fn name(self) -> String {
        match self {
            Term::FirstApex => "first-apex".into(),
            Term::MaxApex => "max-apex".into(),
            Term::FlightDistance(k) => format!("flight-distance:{k}"),
            Term::TotalDistance => "total-distance".into(),
        }
    }

    fn parse(s: &str) -> Result<Term, String> {
        match s {
            "first-apex" => Ok(Term::FirstApex),
            "max-apex" => Ok(Term::MaxApex),
            "total-distance" => Ok(Term::TotalDistance),
            "flight-distance" => Ok(Term::FlightDistance(1)),
            _ => match s.strip_prefix("flight-distance:").map(str::parse::<usize>) {
                Some(Ok(k)) if k >= 1 => Ok(Term::FlightDistance(k)),
                _ => Err(format!(
                    "unknown objective `{s}`: first-apex, max-apex, flight-distance[:K], \
                     total-distance, or mix:TERM=WEIGHT,..."
                )),
            },
        }
    }

    /// The value in body lengths; `None` if the flight it needs never
    /// happened (no lift-off, fewer than K flights, or a flight that had
    /// not landed when the run ended, for a distance): a missing figure,
    /// not a 0.
    fn value(self, fl: &[Flight]) -> Option<f64> {
        match self {
            Term::FirstApex => fl.first().map(|f| f.apex_body_lengths),
            Term::MaxApex => fl.iter().map(|f| f.apex_body_lengths).reduce(f64::max),
            Term::FlightDistance(k) => fl
                .get(k - 1)
                .and_then(|f| f.distance_body_lengths)
                .map(f64::abs),
            Term::TotalDistance => fl
                .iter()
                .filter_map(|f| f.distance_body_lengths)
                .reduce(|a, b| a + b)
                .map(f64::abs),
        }
    }

    /// Landed flights after which this term cannot change (`None`: the
    /// whole run).
    fn decided_after(self) -> Option<usize> {
        match self {
            Term::FirstApex => Some(1),
            Term::FlightDistance(k) => Some(k),
            Term::MaxApex | Term::TotalDistance => None,
        }
    }
}

/// A weighted sum of terms (a named objective is one term of weight 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    pub terms: Vec<(Term, f64)>,
}

impl Objective {
    pub fn single(t: Term) -> Objective {
        Objective {
            terms: vec![(t, 1.0)],
        }
    }

    /// `first-apex`, `max-apex`, `flight-distance[:K]`, `total-distance`,
    /// or `mix:first-apex=1,total-distance=0.5`.
    pub fn parse(s: &str) -> Result<Objective, String> {
        let Some(mix) = s.strip_prefix("mix:") else {
            return Ok(Objective::single(Term::parse(s)?));
        };
        let mut terms = Vec::new();
        for part in mix.split(',') {
            let (name, w) = part
                .split_once('=')
                .ok_or_else(|| format!("mix term `{part}`: expected TERM=WEIGHT"))?;
            let w: f64 = w
                .trim()
                .parse()
                .map_err(|_| format!("mix term `{part}`: weight is not a number"))?;
            if !w.is_finite() {
                return Err(format!("mix term `{part}`: weight must be finite"));
            }
            terms.push((Term::parse(name.trim())?, w));
        }
        if terms.is_empty() {
            return Err("mix: no terms".into());
        }
        Ok(Objective { terms })
    }

    pub fn name(&self) -> String {
        if let [(t, w)] = self.terms[..] {
            if w == 1.0 {
                return t.name();
            }
        }
        let parts: Vec<String> = self
            .terms
            .iter()
            .map(|(t, w)| format!("{}={w}", t.name()))
            .collect();
        format!("mix:{}", parts.join(","))
    }

    /// The objective's value (body lengths) from a run's flights; `None`
    /// unless every term has its flight.
    pub fn value(&self, fl: &[Flight]) -> Option<f64> {
        self.terms
            .iter()
            .map(|&(t, w)| t.value(fl).map(|v| w * v))
            .sum()
    }

    /// What the search ranks a run that lifted off by: the weighted sum
    /// with a missing term counting 0 (a flight that never happened adds
    /// nothing), so that a mix still rewards the terms a run achieves. It
    /// equals [`Objective::value`] whenever that is defined.
    fn partial_value(&self, fl: &[Flight]) -> f64 {
        self.terms
            .iter()
            .map(|&(t, w)| t.value(fl).map_or(0.0, |v| w * v))
            .sum()
    }

    /// Landed flights after which the run may stop (`None`: run to the end).
    pub fn decided_after(&self) -> Option<usize> {
        self.terms
            .iter()
            .map(|(t, _)| t.decided_after())
            .try_fold(0, |m, d| d.map(|d| m.max(d)))
    }
}

/// The result of one cheap run.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// What the search maximises: if the robot lifted off, the objective
    /// with a missing term counting 0 (the objective itself whenever it is
    /// defined); if it never left the ground, `-min lambda_2 / (m g)` in
    /// `[-1, 0]`: how close it came to lifting off. It rises continuously
    /// to 0 at lift-off, so that a search started where nothing jumps has a
    /// slope to climb instead of a plateau.
    pub score: f64,
    /// The objective proper; `None` if a flight it needs never happened.
    pub value: Option<f64>,
    pub flights: Vec<Flight>,
    /// Where the run stopped (s).
    pub end_time: f64,
}

/// Grid points `simulate` would stop at that one `advance` of
/// [`evaluate`] spans. The stepper's trajectory and events do not depend on
/// the communication grid (it steps ahead and serves communication points
/// from its dense output; `the_cheap_evaluation_equals_a_whole_run` checks
/// it), so larger advances give the same flights for less bookkeeping; the
/// lift-off surrogate is sampled every this many grid points.
pub const GRID_POINTS_PER_ADVANCE: u64 = 10;

/// Runs `cfg` to the flights of `simulate`'s run on the grid `k · dt`, but
/// keeps only the event rows, advances [`GRID_POINTS_PER_ADVANCE`] grid
/// points at a time, and stops once the objective is decided or at `t_end`.
pub fn evaluate(cfg: Config, obj: &Objective, dt: f64, t_end: f64) -> Result<Evaluation, RunError> {
    let weight = cfg.params.m() * cfg.params.g;
    let r = cfg.params.r;
    let mut st = Stepper::new(cfg).map_err(|e| RunError::Setup(e.to_string()))?;
    let mut rows: Vec<Row> = Vec::new();
    let mut min_lambda = st.outputs().lambda_2;
    let decided = obj.decided_after();
    let mut landings = 0usize;
    let mut flown = false;
    let n = (t_end / dt - 1e-9).ceil() as u64;
    for k in 0..=n.div_ceil(GRID_POINTS_PER_ADVANCE) {
        let terminated = if k == 0 {
            false // the events at the start (a state that begins slipping)
        } else {
            let target = ((k * GRID_POINTS_PER_ADVANCE) as f64 * dt).min(t_end);
            st.advance(target - st.time())
                .map_err(RunError::Step)?
                .terminated
        };
        for e in st.new_events() {
            landings += usize::from(e.kind == EventKind::Landing);
            flown |= e.kind.begins_flight();
            rows.push(Row {
                outputs: e.outputs,
                event: Some(e.kind),
            });
        }
        if terminated || decided.is_some_and(|d| landings >= d) {
            break;
        }
        if !flown {
            let o = st.outputs();
            if o.phase != Phase::Flight {
                min_lambda = min_lambda.min(o.lambda_2);
            }
        }
    }
    let fl = flights(&rows, r);
    let value = obj.value(&fl);
    let score = if fl.is_empty() {
        -(min_lambda / weight).clamp(0.0, 1.0)
    } else {
        obj.partial_value(&fl)
    };
    Ok(Evaluation {
        score,
        value,
        flights: fl,
        end_time: st.time(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objectives_parse_and_name_themselves() {
        for s in [
            "first-apex",
            "max-apex",
            "flight-distance:2",
            "total-distance",
        ] {
            assert_eq!(Objective::parse(s).unwrap().name(), s);
        }
        let m = Objective::parse("mix:first-apex=1,total-distance=0.5").unwrap();
        assert_eq!(m.terms.len(), 2);
        assert_eq!(m.decided_after(), None);
        assert_eq!(
            Objective::parse("flight-distance:3")
                .unwrap()
                .decided_after(),
            Some(3)
        );
        assert!(Objective::parse("flight-distance:0").is_err());
        assert!(Objective::parse("mix:first-apex").is_err());
        assert!(Objective::parse("highest").is_err());
    }

    fn flight(apex: f64, distance: Option<f64>) -> Flight {
        Flight {
            liftoff_time: 1.0,
            landing_time: distance.map(|_| 1.1),
            apex_y: apex,
            apex_body_lengths: apex,
            distance,
            distance_body_lengths: distance,
            bounce: false,
        }
    }

    /// Red team: a run without the flight an objective needs reported 0,
    /// like a real 0. Its value is missing; the search's partial value
    /// counts only the terms that exist.
    #[test]
    fn a_missing_flight_is_a_missing_value() {
        let apex = Objective::parse("first-apex").unwrap();
        let dist2 = Objective::parse("flight-distance:2").unwrap();
        let total = Objective::parse("total-distance").unwrap();
        let mix = Objective::parse("mix:first-apex=1,flight-distance:2=0.5").unwrap();
        for o in [&apex, &dist2, &total, &mix] {
            assert_eq!(o.value(&[]), None, "{}", o.name());
        }
        let one = [flight(0.3, Some(-0.4))];
        assert_eq!(apex.value(&one), Some(0.3));
        assert_eq!(total.value(&one), Some(0.4));
        assert_eq!(dist2.value(&one), None);
        assert_eq!(mix.value(&one), None);
        assert_eq!(mix.partial_value(&one), 0.3);
        // A flight still in the air at the end has no distance.
        assert_eq!(total.value(&[flight(0.3, None)]), None);
        let two = [flight(0.3, Some(-0.4)), flight(0.2, Some(1.0))];
        assert_eq!(mix.value(&two), Some(0.3 + 0.5));
        assert_eq!(mix.partial_value(&two), 0.3 + 0.5);
    }
}
