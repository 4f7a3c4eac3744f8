//! NP3P (Chen & Chang 2004, Section 3): exactness over random simulator triples, the special cases, and the
//! polynomial root finder on hard polynomials.

use nalgebra::Vector3;
use resect_core::geometry::poly::{mul, real_roots};
use resect_core::gpnp::np3p::{np3p, np3p_reporting};
use resect_core::gpnp::special_cases::Geometry3;
use resect_core::pose::{rotation_angle, Pose};
use resect_core::sim::chen_chang_scene;

type V3 = Vector3<f64>;

fn pose_error(truth: &Pose, p: &Pose) -> (f64, f64) {
    let rot = rotation_angle(&truth.rotation, &p.rotation);
    let tr = (truth.translation - p.translation).norm() / truth.translation.norm().max(1e-300);
    (rot, tr)
}

fn best_error(truth: &Pose, poses: &[Pose]) -> f64 {
    poses
        .iter()
        .map(|p| {
            let (r, t) = pose_error(truth, p);
            r.max(t)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The condition number of the side equations in the ray parameters at the true solution (normalized frame),
/// the sensitivity of the solution to rounding in the data.
fn condition(truth: &Pose, p: &[V3; 3], c: &[V3; 3], v: &[V3; 3]) -> f64 {
    let q: Vec<V3> = p.iter().map(|x| truth.transform(x)).collect();
    let scale = (p[0] - p[1])
        .norm()
        .max((p[0] - p[2]).norm())
        .max((p[1] - p[2]).norm());
    let mut j = nalgebra::Matrix3::zeros();
    for (k, &(a, b)) in [(0usize, 1usize), (0, 2), (1, 2)].iter().enumerate() {
        let d = (q[a] - q[b]) / scale;
        j[(k, a)] = 2.0 * d.dot(&v[a]);
        j[(k, b)] = -2.0 * d.dot(&v[b]);
    }
    let _ = c;
    let sv = j.singular_values();
    sv.max() / sv.min()
}

fn from_roots(roots: &[f64], lead: f64) -> Vec<f64> {
    roots.iter().fold(vec![lead], |p, r| mul(&p, &[-r, 1.0]))
}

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

#[test]
fn np3p_recovers_the_true_pose_of_random_triples() {
    let (mut solved, mut singular, mut most, mut worst) = (0, 0, 0usize, 0.0f64);
    let mut histogram = [0usize; 9];
    let mut failures = Vec::new();
    for seed in 0..2000u64 {
        let w = 20.0 + 120.0 * (seed % 7) as f64 / 6.0;
        let s = chen_chang_scene(3, w, 0.0, (10.0, 500.0), seed).unwrap();
        let pts = [s.object_points[0], s.object_points[1], s.object_points[2]];
        let o = [s.rays.origins[0], s.rays.origins[1], s.rays.origins[2]];
        let d = [
            s.rays.directions[0],
            s.rays.directions[1],
            s.rays.directions[2],
        ];
        let (poses, geometry) = np3p_reporting(&pts, (&o, &d));
        if matches!(
            geometry,
            Geometry3::CollinearPoints | Geometry3::Orthographic
        ) {
            singular += 1;
            continue;
        }
        most = most.max(poses.len());
        histogram[poses.len().min(8)] += 1;
        let e = best_error(&s.pose_true, &poses);
        if e <= 1e-8 {
            solved += 1;
            worst = worst.max(e);
        } else {
            failures.push((seed, e, poses.len(), condition(&s.pose_true, &pts, &o, &d)));
        }
    }
    println!(
        "np3p: {solved} of {} non-singular triples solved to 1e-8 (worst {worst:.2e}), {singular} singular, \
         at most {most} real solutions; solutions histogram {histogram:?}",
        2000 - singular
    );
    assert!(
        failures.is_empty(),
        "failures (seed, error, count): {failures:?}"
    );
    assert!(most <= 8);
}

#[test]
fn np3p_special_cases() {
    let pts = [
        V3::new(0.0, 0.0, 0.0),
        V3::new(2.0, 0.0, 0.5),
        V3::new(0.3, 1.5, -0.4),
    ];
    let truth = Pose::new(
        resect_core::pose::matrix_from_rvec(&V3::new(0.3, -0.2, 0.5)),
        V3::new(0.5, -1.0, 8.0),
    );
    let q: Vec<V3> = pts.iter().map(|p| truth.transform(p)).collect();
    // Perspective: all rays from one centre (with origins moved along the rays, before and after the centre).
    let centre = V3::new(0.2, 0.1, -0.3);
    let dirs = [0, 1, 2].map(|k| (q[k] - centre).normalize());
    let origins = [centre - dirs[0] * 1.0, centre + dirs[1] * 2.0, centre];
    let (poses, g) = np3p_reporting(&pts, (&origins, &dirs));
    assert!(matches!(g, Geometry3::Perspective { .. }), "{g:?}");
    assert!(best_error(&truth, &poses) < 1e-9, "{poses:?}");
    // Partially parallel: rays 0 and 2 parallel.
    let dirs = [
        V3::new(0.0, 0.0, 1.0),
        (q[1] - V3::new(1.0, 0.0, 0.0)).normalize(),
        V3::new(0.0, 0.0, 1.0),
    ];
    let origins = [
        q[0] - dirs[0] * 3.0,
        V3::new(1.0, 0.0, 0.0),
        q[2] - dirs[2] * 5.0,
    ];
    let (poses, g) = np3p_reporting(&pts, (&origins, &dirs));
    assert!(matches!(g, Geometry3::PartiallyParallel { .. }), "{g:?}");
    assert!(best_error(&truth, &poses) < 1e-9, "{poses:?}");
    // Parallel planes: every direction in the x-y plane, origins at different heights.
    let origins = [0, 1, 2].map(|k| V3::new(-1.0 - k as f64, 0.5 * k as f64, q[k].z));
    let dirs = [0, 1, 2].map(|k| (q[k] - origins[k]).normalize());
    let (poses, g) = np3p_reporting(&pts, (&origins, &dirs));
    assert!(matches!(g, Geometry3::ParallelPlanes { .. }), "{g:?}");
    assert!(best_error(&truth, &poses) < 1e-9, "{poses:?}");
    // Singular: all rays parallel, collinear points; and NaN.
    let par = [V3::z(); 3];
    let origins = [0, 1, 2].map(|k| q[k] - V3::z() * 4.0);
    assert_eq!(
        np3p_reporting(&pts, (&origins, &par)).1,
        Geometry3::Orthographic
    );
    assert!(np3p(&pts, (&origins, &par)).is_empty());
    let line = [V3::zeros(), V3::new(1.0, 1.0, 1.0), V3::new(2.0, 2.0, 2.0)];
    assert!(np3p(&line, (&origins, &dirs)).is_empty());
    let mut bad = pts;
    bad[1].x = f64::NAN;
    assert!(np3p(&bad, (&origins, &dirs)).is_empty());
    assert!(np3p(&pts, (&origins, &[V3::zeros(); 3])).is_empty());
}
