//! Chi-square distribution: the tests that decide whether a residual is explained by the noise.
//!
//! The regularized lower incomplete gamma function by its power series (x < a + 1) and by Lentz's continued
//! fraction for the upper one otherwise (Abramowitz & Stegun 6.5.29 and 6.5.31); ln Gamma by the Lanczos
//! approximation (g = 7, 9 terms), accurate to about 1e-15.

/// ln Gamma(x) for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularized lower incomplete gamma function P(a, x), a > 0, x >= 0.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefactor = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() + log_prefactor).exp().min(1.0)
    } else {
        // Lentz's method for the continued fraction of Q(a, x)
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - (log_prefactor + h.ln()).exp()).max(0.0)
    }
}

/// The chi-square cumulative distribution with `dof` degrees of freedom.
pub fn chi_square_cdf(x: f64, dof: f64) -> f64 {
    gamma_p(0.5 * dof, 0.5 * x)
}

/// The `p` quantile of the chi-square distribution with `dof` degrees of freedom (bisection on the CDF).
pub fn chi_square_quantile(p: f64, dof: f64) -> f64 {
    if p.is_nan() || p <= 0.0 || dof.is_nan() || dof <= 0.0 {
        return 0.0;
    }
    let p = p.min(1.0 - 1e-15);
    let (mut lo, mut hi) = (0.0, dof.max(1.0));
    // Bracket the quantile (capped: 2^1100 overflows to infinity long before).
    for _ in 0..1100 {
        let below = chi_square_cdf(hi, dof) < p; // false for NaN too
        if !below {
            break;
        }
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if chi_square_cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        // even degrees of freedom have a closed form: P(X <= x) = 1 - exp(-x/2) sum_{j<k/2} (x/2)^j / j!
        for dof in [2.0, 4.0, 10.0] {
            for x in [0.3, 2.0, 7.5, 30.0] {
                let m = (dof / 2.0) as usize;
                let mut sum = 0.0;
                let mut term = 1.0;
                for j in 0..m {
                    if j > 0 {
                        term *= x / 2.0 / j as f64;
                    }
                    sum += term;
                }
                let exact = 1.0 - (-x / 2.0f64).exp() * sum;
                assert!((chi_square_cdf(x, dof) - exact).abs() < 1e-12, "{dof} {x}");
            }
        }
        // tabulated quantiles
        assert!((chi_square_quantile(0.95, 1.0) - 3.841_458_820_694_124).abs() < 1e-9);
        assert!((chi_square_quantile(0.95, 2.0) - 5.991_464_547_107_979).abs() < 1e-9);
        assert!((chi_square_quantile(0.99, 10.0) - 23.209_251_158_954_36).abs() < 1e-8);
        assert!((chi_square_quantile(0.99, 4.0) - 13.276_704_135_987_6).abs() < 1e-8);
        assert!((chi_square_quantile(0.5, 3.0) - 2.365_973_884_375_338).abs() < 1e-8);
        assert!((chi_square_quantile(0.99, 2.0) + 2.0 * 0.01f64.ln()).abs() < 1e-9);
        assert_eq!(chi_square_quantile(0.95, 0.0), 0.0);
        assert_eq!(chi_square_quantile(f64::NAN, 3.0), 0.0);
    }
}
