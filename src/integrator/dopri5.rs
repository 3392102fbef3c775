//! Dormand–Prince 5(4) with FSAL and Hairer's 4th-order dense output, on
//! fixed-size vectors (no heap). One call = one step attempt; the caller owns
//! step-size control, events and restarts, because in a hybrid system those
//! depend on the mode (see `sim::stepper`).

use nalgebra::SVector;

/// A right-hand side `y' = f(t, y)`.
pub trait Rhs<const N: usize> {
    fn eval(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N>;
}

impl<const N: usize, F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>> Rhs<N> for F {
    fn eval(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N> {
        self(t, y)
    }
}

// Butcher tableau (Dormand & Prince 1980).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error weights: 5th-order minus embedded 4th-order solution.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer, Nørsett & Wanner, `dopri5` contd5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// The continuous extension of one step over `[t0, t0 + h]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Dense<const N: usize> {
    pub t0: f64,
    pub h: f64,
    r: [SVector<f64, N>; 5],
}

impl<const N: usize> Dense<N> {
    /// The interpolated state at `t` in `[t0, t0 + h]`.
    #[inline]
    pub fn eval(&self, t: f64) -> SVector<f64, N> {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let r = &self.r;
        r[0] + (r[1] + (r[2] + (r[3] + r[4] * s1) * s) * s1) * s
    }

    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// Every coefficient finite and the interval proper (for states that
    /// come from outside, e.g. a deserialized FMU state).
    pub fn is_finite(&self) -> bool {
        self.t0.is_finite()
            && self.h.is_finite()
            && self.h > 0.0
            && self.r.iter().all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// Result of one attempted step.
#[derive(Debug, Clone, Copy)]
pub struct Step<const N: usize> {
    pub y1: SVector<f64, N>,
    /// `f(t0 + h, y1)`: the first stage of the next step (FSAL).
    pub f1: SVector<f64, N>,
    /// Scaled RMS error estimate; the step is acceptable when `<= 1`.
    pub err: f64,
    pub dense: Dense<N>,
}

/// One Dormand–Prince step from `(t0, y0)` with `f0 = f(t0, y0)`. The
/// error norm is the RMS over `n_err` components: components beyond those
/// that a model uses stay zero and add nothing to the sum, so dividing by
/// the number in use gives a model with fewer the same step sizes as if
/// the vector were its own length.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn step<const N: usize, F: Rhs<N>>(
    f: &F,
    t0: f64,
    y0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    h: f64,
    rtol: f64,
    atol: f64,
    n_err: usize,
) -> Step<N> {
    let k1 = *f0;
    let k2 = f.eval(t0 + C2 * h, &(y0 + k1 * (h * A21)));
    let k3 = f.eval(t0 + C3 * h, &(y0 + (k1 * A31 + k2 * A32) * h));
    let k4 = f.eval(t0 + C4 * h, &(y0 + (k1 * A41 + k2 * A42 + k3 * A43) * h));
    let k5 = f.eval(
        t0 + C5 * h,
        &(y0 + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
    );
    let k6 = f.eval(
        t0 + h,
        &(y0 + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
    );
    let y1 = y0 + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
    let t1 = t0 + h;
    let k7 = f.eval(t1, &y1);
    let e = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
    let mut sum = 0.0;
    for i in 0..N {
        let sk = atol + rtol * y0[i].abs().max(y1[i].abs());
        let q = e[i] / sk;
        sum += q * q;
    }
    let err = (sum / n_err as f64).sqrt();
    let dy = y1 - y0;
    let bspl = k1 * h - dy;
    let dense = Dense {
        t0,
        h,
        r: [
            *y0,
            dy,
            bspl,
            dy - k7 * h - bspl,
            (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
        ],
    };
    Step {
        y1,
        f1: k7,
        err,
        dense,
    }
}

/// Step-size factor after an error estimate `err` (elementary controller,
/// safety 0.9, growth limited to [0.2, 5], no growth right after a rejection).
#[inline]
pub fn next_factor(err: f64, rejected: bool) -> f64 {
    let fac = if err == 0.0 {
        5.0
    } else {
        0.9 * err.powf(-0.2)
    };
    fac.clamp(0.2, if rejected { 1.0 } else { 5.0 })
}

/// A starting step size (Hairer, Nørsett & Wanner, II.4), bounded by `hmax`;
/// norms over `n_err` components as in [`step`].
#[allow(clippy::too_many_arguments)]
pub fn initial_step<const N: usize, F: Rhs<N>>(
    f: &F,
    t0: f64,
    y0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    rtol: f64,
    atol: f64,
    hmax: f64,
    n_err: usize,
) -> f64 {
    let norm = |v: &SVector<f64, N>| {
        let mut s = 0.0;
        for i in 0..N {
            let q = v[i] / (atol + rtol * y0[i].abs());
            s += q * q;
        }
        (s / n_err as f64).sqrt()
    };
    let d0 = norm(y0);
    let d1 = norm(f0);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(hmax);
    let y1 = y0 + f0 * h0;
    let f1 = f.eval(t0 + h0, &y1);
    let d2 = norm(&(f1 - f0)) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    // Where the slope changes so fast over h0 that d2 overflows (a
    // reference table with rows 1e-300 s apart), h1 is 0: a step of h0 is
    // still one the controller can judge, and 0 is none.
    let h = (100.0 * h0).min(h1).min(hmax);
    if h > 0.0 {
        h
    } else {
        h0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// y0' = -y0², y1' = y0 from (1, 0): y0 = 1/(1+t), y1 = ln(1+t).
    /// Nonlinear on purpose: on linear problems the DP5 continuous extension
    /// is one order better than in general, and would hide its true order.
    fn osc(_t: f64, y: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(-y[0] * y[0], y[0])
    }

    /// Local error of the step is O(h^6) and of the dense output O(h^5):
    /// halving h divides them by about 64 and 32.
    #[test]
    fn orders_of_step_and_dense_output() {
        let y0 = Vector2::new(1.0, 0.0);
        let f0 = osc(0.0, &y0);
        let errs = |h: f64| {
            let s = step(&osc, 0.0, &y0, &f0, h, 1e-6, 1e-6, 2);
            let exact = |t: f64| Vector2::new(1.0 / (1.0 + t), (1.0 + t).ln());
            let e_end = (s.y1 - exact(h)).norm();
            let tm = 0.37 * h;
            let e_mid = (s.dense.eval(tm) - exact(tm)).norm();
            (e_end, e_mid)
        };
        let (a1, b1) = errs(0.04);
        let (a2, b2) = errs(0.02);
        let p_end = (a1 / a2).log2();
        let p_mid = (b1 / b2).log2();
        assert!(p_end > 5.5 && p_end < 6.5, "step order {p_end}");
        assert!(p_mid > 4.5 && p_mid < 5.5, "dense order {p_mid}");
        // The continuous extension reproduces the step's ends.
        let s = step(&osc, 0.0, &y0, &f0, 0.1, 1e-6, 1e-6, 2);
        assert!((s.dense.eval(0.0) - y0).norm() < 1e-15);
        assert!((s.dense.eval(0.1) - s.y1).norm() < 1e-15);
    }
}
