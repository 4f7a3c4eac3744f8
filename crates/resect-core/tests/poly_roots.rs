//! The real roots of polynomials up to degree 8 (`poly::real_roots`, the solver under NP3P's eighth-order
//! equation) on hard polynomials: roots spread over decades, double, close and quadruple roots, none at all.

use resect_core::geometry::poly::{mul, real_roots};

/// The polynomial `lead * prod (x - r)` over `roots`, coefficients from the constant term up.
fn from_roots(roots: &[f64], lead: f64) -> Vec<f64> {
    roots.iter().fold(vec![lead], |p, r| mul(&p, &[-r, 1.0]))
}

/// Every expected root lies within `tol` of a found one.
fn assert_roots(found: &[f64], expected: &[f64], tol: f64) {
    for e in expected {
        let d = found
            .iter()
            .map(|f| (f - e).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= tol,
            "root {e} missing (closest at {d}); found {found:?}"
        );
    }
}

#[test]
fn root_finder_on_hard_polynomials() {
    // Eight real roots spread over four decades.
    let eight = [-40.0, -3.5, -1.0, 0.01, 0.3, 2.0, 9.0, 120.0];
    let r = real_roots(&from_roots(&eight, 0.7));
    assert_eq!(r.len(), 8, "{r:?}");
    assert_roots(&r, &eight, 1e-9);
    // A double root among simple ones, degree 8 (with a complex pair).
    let p = mul(
        &from_roots(&[1.5, 1.5, -2.0, 0.25, 4.0, -7.0], 1.0),
        &[1.0, 0.0, 1.0],
    );
    let r = real_roots(&p);
    assert_roots(&r, &[1.5, -2.0, 0.25, 4.0, -7.0], 1e-7);
    assert!(r.len() <= 6, "{r:?}");
    // Two roots 1e-6 apart, and a third close pair 1e-5 apart, beside simple roots.
    let close = [1.0, 1.0 + 1e-6, -0.5, -0.5 + 1e-5, 3.0, 6.0, -9.0, 0.1];
    let r = real_roots(&from_roots(&close, -2.0));
    assert_eq!(r.len(), 8, "{r:?}");
    assert_roots(&r, &close, 1e-9);
    // A double root that is the only real root, and a quadruple root.
    let r = real_roots(&mul(&from_roots(&[2.0, 2.0], 1.0), &[1.0, 0.0, 1.0]));
    assert_roots(&r, &[2.0], 1e-7);
    let r = real_roots(&from_roots(&[-1.0, -1.0, -1.0, -1.0, 5.0], 1.0));
    assert_roots(&r, &[-1.0, 5.0], 1e-3);
    // No real root.
    let p = mul(&[1.0, 0.0, 1.0], &mul(&[2.0, 1.0, 1.0], &[5.0, 0.0, 1.0]));
    assert!(real_roots(&p).is_empty());
}
