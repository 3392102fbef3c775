//! Root bracketing for event location on a step's dense output.

/// Finds where `g` changes sign in `[a, b]`, given `g(a) > 0 >= g(b)`, by the
/// Illinois variant of regula falsi. Returns the right end of a bracket of
/// width at most `tol`: `g` is already `<= 0` there, so the mode switched at
/// that time is consistent with the state.
pub fn find_crossing(mut g: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let mut ga = g(a);
    let mut gb = g(b);
    debug_assert!(ga > 0.0 && gb <= 0.0);
    let mut side = 0i8;
    let mut width_before = b - a;
    for i in 0..400 {
        if b - a <= tol {
            break;
        }
        // Every third trial checks progress: if the bracket has not halved,
        // bisect (regula falsi crawls on roots of high multiplicity).
        let mut c = if i % 3 == 2 && b - a > 0.5 * width_before {
            0.5 * (a + b)
        } else {
            (a * gb - b * ga) / (gb - ga)
        };
        if i % 3 == 2 {
            width_before = b - a;
        }
        // Keep the trial strictly inside so the bracket always shrinks.
        let lo = a + 0.01 * (b - a);
        let hi = b - 0.01 * (b - a);
        if !(c > lo && c < hi) {
            c = c.clamp(lo, hi);
        }
        let gc = g(c);
        if gc > 0.0 {
            a = c;
            ga = gc;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            gb = gc;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_simple_root_to_tolerance() {
        let r = find_crossing(|t: f64| 2.0 - t * t, 0.0, 3.0, 1e-13);
        assert!((r - 2f64.sqrt()).abs() < 2e-13);
        assert!(2.0 - r * r <= 0.0);
    }

    #[test]
    fn handles_flat_functions() {
        let r = find_crossing(|t: f64| (1.0 - t).powi(5), 0.0, 1.5, 1e-12);
        assert!((r - 1.0).abs() < 1e-2, "{r}");
    }
}
