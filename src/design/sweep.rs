//! Samples of the model's parameters: a full grid or a seeded Latin
//! hypercube over named ranges, and the figures of one run per sample.

use crate::cli::run::Summary;

/// `name=lo:hi:n` (a grid axis) or `name=lo:hi` (a Latin-hypercube range).
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    /// Grid points (`None` for a range given without a count).
    pub n: Option<usize>,
    /// The argument as given (`mu=0.2:1.0:9`), for messages.
    pub spec: String,
}

impl Vary {
    pub fn parse(s: &str) -> Result<Vary, String> {
        let bad = |why: &str| format!("--vary `{s}`: {why} (expected NAME=LO:HI[:N])");
        let (name, range) = s.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let parts: Vec<&str> = range.split(':').map(str::trim).collect();
        if !(2..=3).contains(&parts.len()) {
            return Err(bad("need LO:HI or LO:HI:N"));
        }
        let num = |p: &str| p.parse::<f64>().map_err(|_| bad("not a number"));
        let (lo, hi) = (num(parts[0])?, num(parts[1])?);
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(bad("bounds must be finite"));
        }
        let n = match parts.get(2) {
            Some(p) => match p.parse::<usize>() {
                Ok(n) if n >= 1 => Some(n),
                _ => return Err(bad("N must be a positive integer")),
            },
            None => None,
        };
        if n == Some(1) && lo != hi {
            return Err(bad("one grid point needs LO = HI"));
        }
        Ok(Vary {
            name: name.trim().to_string(),
            lo,
            hi,
            n,
            spec: s.to_string(),
        })
    }

    /// The grid values: `n` evenly spaced from `lo` to `hi`, both included,
    /// as `lo (1 - f) + hi f` with `f = i / (n - 1)`: the ends are the
    /// bounds exactly and simple points come out exact (`0.2:1.0:3` has
    /// 0.6, where `lo + (hi - lo) f` gave 0.6000000000000001).
    pub fn values(&self) -> Vec<f64> {
        let n = self.n.unwrap_or(1);
        if n == 1 {
            return vec![self.lo];
        }
        (0..n)
            .map(|i| {
                let f = i as f64 / (n - 1) as f64;
                self.lo * (1.0 - f) + self.hi * f
            })
            .collect()
    }
}

/// Every combination of the axes' values, the first axis slowest.
pub fn grid(axes: &[Vary]) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new()];
    for a in axes {
        let vals = a.values();
        out = out
            .into_iter()
            .flat_map(|p| {
                vals.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
    }
    out
}

/// SplitMix64: a tiny, fully specified generator, so that a Latin
/// hypercube of a seed is the same on every machine and version (no
/// dependency whose stream might change).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn below(&mut self, n: usize) -> usize {
        (self.uniform() * n as f64) as usize
    }
}

/// `n` points of a Latin hypercube over the ranges: in each dimension
/// every one of the `n` equal strata holds exactly one point, uniform
/// within it; the strata are matched across dimensions by a seeded shuffle.
pub fn latin_hypercube(axes: &[Vary], n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix(seed);
    let mut pts = vec![Vec::with_capacity(axes.len()); n];
    for a in axes {
        let mut strata: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = rng.below(i + 1);
            strata.swap(i, j);
        }
        for (p, s) in pts.iter_mut().zip(strata) {
            let u = (s as f64 + rng.uniform()) / n as f64;
            p.push(a.lo + (a.hi - a.lo) * u);
        }
    }
    pts
}

/// The summary figures of a sweep row, by column name.
pub const FIGURES: [&str; 11] = [
    "liftoff_time",
    "landing_time",
    "landing_x",
    "apex_y",
    "apex_body_lengths",
    "jumps",
    "landings",
    "max_apex_body_lengths",
    "first_distance_body_lengths",
    "total_distance_body_lengths",
    "end_time",
];

/// The figures of a run, in the order of [`FIGURES`] (`None` where the
/// run has none, e.g. no landing).
pub fn figures(s: &Summary) -> Vec<Option<f64>> {
    let first_distance = s.flights.first().and_then(|f| f.distance_body_lengths);
    // Missing (an empty cell) without a landed flight, not a 0.
    let total = s
        .flights
        .iter()
        .filter_map(|f| f.distance_body_lengths)
        .reduce(|a, b| a + b);
    vec![
        s.liftoff_time,
        s.landing_time,
        s.landing_x,
        s.apex_y,
        s.apex_body_lengths,
        Some(s.jumps as f64),
        Some(s.landings as f64),
        s.max_apex_body_lengths,
        first_distance,
        total,
        Some(s.end_time),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_every_combination_with_exact_ends() {
        let a = [
            Vary::parse("mu=0.2:1.0:9").unwrap(),
            Vary::parse("m_p=0.10:0.15:6").unwrap(),
        ];
        let g = grid(&a);
        assert_eq!(g.len(), 54);
        assert_eq!(g[0], vec![0.2, 0.10]);
        assert_eq!(g[5], vec![0.2, 0.15]);
        assert_eq!(g[53], vec![1.0, 0.15]);
        assert!((g[6][0] - 0.3).abs() < 1e-15);
        assert_eq!(
            Vary::parse("mu=0.2:1.0:3").unwrap().values(),
            [0.2, 0.6, 1.0]
        );
        assert!(Vary::parse("mu=0.2").is_err());
        assert!(Vary::parse("mu=0.2:x:3").is_err());
        assert!(Vary::parse("mu=0.2:1:0").is_err());
    }

    #[test]
    fn latin_hypercube_fills_each_stratum_once_and_is_seeded() {
        let a = [
            Vary::parse("mu=0.2:1.0").unwrap(),
            Vary::parse("e_n=0:1").unwrap(),
        ];
        let n = 20;
        let p = latin_hypercube(&a, n, 5);
        for (d, ax) in a.iter().enumerate() {
            let mut seen = vec![false; n];
            for q in &p {
                let s = ((q[d] - ax.lo) / (ax.hi - ax.lo) * n as f64).floor() as usize;
                assert!(!seen[s], "stratum {s} twice");
                seen[s] = true;
            }
        }
        assert_eq!(p, latin_hypercube(&a, n, 5));
        assert_ne!(p, latin_hypercube(&a, n, 6));
    }
}
