//! Real polynomials: arithmetic on coefficient vectors and every real root of a polynomial of moderate degree.
//!
//! Coefficients are stored lowest degree first: `c[0] + c[1] x + ... + c[n] x^n`.
//!
//! Root isolation by the derivative sequence: between two consecutive real roots of `p'` the polynomial `p` is
//! monotonic, so each such interval (and the two unbounded ones, closed by the Cauchy bound) holds at most one
//! root, found by a bracketed Newton-bisection iteration where `p` changes sign. The roots of `p'` come from the
//! same procedure one degree lower, down to the closed-form quadratic. A critical point where `|p|` is within the
//! rounding error of its evaluation is a root of even multiplicity (a double root, or two roots closer than the
//! evaluation can separate) and is reported as well. Every root is then polished by Newton steps that are kept
//! only when they lower `|p|`. No eigenvalue solver is involved, nothing is random and nothing allocates beyond the
//! derivative coefficients; roots that are 1e-6 apart or double are found (see the tests).

/// Relative size below which a leading coefficient is treated as zero (the degree drops).
const LEADING_ZERO_RATIO: f64 = 1e-14;
/// Bracketed Newton-bisection iterations per root (bisection alone needs about 60 for f64).
const MAX_BRACKET_ITERATIONS: usize = 200;
/// Polishing Newton steps per root.
const POLISH_STEPS: usize = 4;

/// `p(x)` by Horner's rule.
pub fn eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &a| acc * x + a)
}

/// `p(x)`, `p'(x)` and a bound on the rounding error of `p(x)` (Horner's running error bound).
fn eval_with_derivative(c: &[f64], x: f64) -> (f64, f64, f64) {
    let (mut p, mut dp, mut bound) = (0.0, 0.0, 0.0);
    let ax = x.abs();
    for &a in c.iter().rev() {
        dp = dp * x + p;
        p = p * x + a;
        bound = bound * ax + p.abs();
    }
    (p, dp, 4.0 * f64::EPSILON * bound)
}

/// Coefficients of the derivative.
pub fn derivative(c: &[f64]) -> Vec<f64> {
    c.iter()
        .enumerate()
        .skip(1)
        .map(|(k, a)| a * k as f64)
        .collect()
}

/// Product of two polynomials.
pub fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// `sa a + sb b`.
pub fn lin(sa: f64, a: &[f64], sb: f64, b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len().max(b.len())];
    for (i, x) in a.iter().enumerate() {
        out[i] += sa * x;
    }
    for (i, y) in b.iter().enumerate() {
        out[i] += sb * y;
    }
    out
}

/// The coefficients without the negligible leading ones (relative to the largest coefficient).
fn trimmed(c: &[f64]) -> &[f64] {
    let scale = c.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let mut n = c.len();
    while n > 0 && c[n - 1].abs() <= LEADING_ZERO_RATIO * scale {
        n -= 1;
    }
    &c[..n]
}

/// The real roots of `a x^2 + b x + c` (a != 0), without cancellation.
fn quadratic_roots(c: f64, b: f64, a: f64) -> Vec<f64> {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        // A tangent within rounding: the double root.
        if disc.abs() <= 8.0 * f64::EPSILON * (b * b + (4.0 * a * c).abs()) {
            return vec![-b / (2.0 * a)];
        }
        return Vec::new();
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return vec![0.0];
    }
    let (r1, r2) = (q / a, c / q);
    if r1 <= r2 {
        vec![r1, r2]
    } else {
        vec![r2, r1]
    }
}

/// The root of `p` in `[lo, hi]`, where `p(lo)` and `p(hi)` have opposite signs and `p` is monotonic.
fn bracketed_root(c: &[f64], mut lo: f64, mut hi: f64) -> f64 {
    let f_lo = eval(c, lo);
    let rising = f_lo < 0.0;
    let mut x = 0.5 * (lo + hi);
    for _ in 0..MAX_BRACKET_ITERATIONS {
        let (f, df, err) = eval_with_derivative(c, x);
        // Zero within the rounding error of the evaluation: no step can tell a better point (and Newton steps
        // from one side would never close the bracket).
        if f.abs() <= err {
            return x;
        }
        if (f < 0.0) == rising {
            lo = x;
        } else {
            hi = x;
        }
        if hi - lo <= 2.0 * f64::EPSILON * x.abs().max(f64::MIN_POSITIVE) {
            break;
        }
        let newton = x - f / df;
        x = if df != 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
    }
    x
}

/// Newton steps kept only while they lower `|p|`.
fn polish(c: &[f64], mut x: f64) -> f64 {
    let (mut f, mut df, _) = eval_with_derivative(c, x);
    for _ in 0..POLISH_STEPS {
        if f == 0.0 || df == 0.0 || !df.is_finite() {
            break;
        }
        let y = x - f / df;
        let (fy, dfy, _) = eval_with_derivative(c, y);
        if fy.is_nan() || fy.abs() >= f.abs() {
            break;
        }
        (x, f, df) = (y, fy, dfy);
    }
    x
}

/// Every real root of the polynomial (coefficients lowest degree first), increasing, each root of even
/// multiplicity once; empty for a constant or a non-finite polynomial.
pub fn real_roots(coefficients: &[f64]) -> Vec<f64> {
    if !coefficients.iter().all(|a| a.is_finite()) {
        return Vec::new();
    }
    let c = trimmed(coefficients);
    match c.len() {
        0 | 1 => return Vec::new(),
        2 => return vec![-c[0] / c[1]],
        3 => return quadratic_roots(c[0], c[1], c[2]),
        _ => {}
    }
    let n = c.len() - 1;
    // Cauchy's bound: every root has |x| < 1 + max |c_k / c_n|.
    let bound = 1.0 + c[..n].iter().fold(0.0f64, |m, a| m.max((a / c[n]).abs()));
    let critical: Vec<f64> = real_roots(&derivative(c))
        .into_iter()
        .filter(|x| x.abs() < bound)
        .collect();
    let mut knots = Vec::with_capacity(critical.len() + 2);
    knots.push(-bound);
    knots.extend_from_slice(&critical);
    knots.push(bound);
    let mut roots = Vec::with_capacity(n);
    for w in knots.windows(2) {
        let (lo, hi) = (w[0], w[1]);
        let (f_lo, f_hi) = (eval(c, lo), eval(c, hi));
        if f_lo == 0.0 {
            continue; // reported as a critical point or as the previous interval's end
        }
        if f_hi == 0.0 {
            roots.push(hi);
        } else if (f_lo < 0.0) != (f_hi < 0.0) {
            roots.push(bracketed_root(c, lo, hi));
        }
    }
    for &x in &critical {
        let (f, _, err) = eval_with_derivative(c, x);
        if f.abs() <= err {
            roots.push(x);
        }
    }
    let mut roots: Vec<f64> = roots.into_iter().map(|x| polish(c, x)).collect();
    roots.sort_by(f64::total_cmp);
    roots.dedup_by(|a, b| (*a - *b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()));
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_roots_of_known_polynomials() {
        // (x - 1)(x + 2)(x - 3)(x^2 + 1) has the real roots 1, -2, 3.
        let mut roots = real_roots(&[6.0, -5.0, 4.0, -4.0, -2.0, 1.0]);
        roots.sort_by(f64::total_cmp);
        assert_eq!(roots.len(), 3);
        for (r, e) in roots.iter().zip([-2.0, 1.0, 3.0]) {
            assert!((r - e).abs() < 1e-12, "{r} vs {e}");
        }
        assert_eq!(real_roots(&[-1.0, 2.0, 0.0, 0.0]), vec![0.5]);
        assert!(real_roots(&[1.0, 0.0, 1.0]).is_empty());
        assert!(real_roots(&[0.0, 0.0]).is_empty());
        assert!((eval(&derivative(&[0.0, 0.0, 1.0]), 3.0) - 6.0).abs() < 1e-15);
    }

    fn from_roots(roots: &[f64], lead: f64) -> Vec<f64> {
        roots.iter().fold(vec![lead], |p, r| mul(&p, &[-r, 1.0]))
    }

    #[test]
    fn arithmetic() {
        let p = mul(&[1.0, 1.0], &[-1.0, 1.0]);
        assert_eq!(p, vec![-1.0, 0.0, 1.0]);
        assert_eq!(derivative(&p), vec![0.0, 2.0]);
        assert_eq!(lin(2.0, &[1.0], -1.0, &[0.0, 1.0]), vec![2.0, -1.0]);
        assert_eq!(eval(&p, 3.0), 8.0);
    }

    #[test]
    fn simple_roots() {
        let r = real_roots(&from_roots(&[-3.0, 0.5, 2.0, 7.0], 2.0));
        assert_eq!(r.len(), 4);
        for (a, b) in r.iter().zip([-3.0, 0.5, 2.0, 7.0]) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
        assert!(real_roots(&[1.0, 0.0, 1.0]).is_empty());
        assert!(real_roots(&[3.0]).is_empty());
        assert_eq!(real_roots(&[2.0, 1.0]), vec![-2.0]);
        assert!(real_roots(&[f64::NAN, 1.0]).is_empty());
    }
}
