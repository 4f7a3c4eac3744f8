//! The closed-form special cases of NP3P (Chen & Chang 2004, Section 3.2): each case detected and solved on a
//! fixed triple (perspective, partially parallel, parallel planes; the singular orthographic case); and Cases 3
//! (parallel planes) and 4 (linear pushbroom) on random noise-free instances: the true pose among the solutions,
//! detection, the forced cases, and agreement with the general eighth-order path.

use nalgebra::Vector3;
use resect_core::camera::Rays;
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::gpnp::np3p::{np3p, np3p_reporting, np3p_with_case, Np3pCase};
use resect_core::gpnp::special_cases::{classify3, Geometry3};
use resect_core::pose::Pose;
use resect_core::rng::Rng;

mod common;
use common::{best_rotation_or_translation_error, rotation_or_translation_error, stat};

type V3 = Vector3<f64>;

const INSTANCES: usize = 5000;

/// A random world triangle and true pose (points 2-20 units in front of the device).
fn random_problem(rng: &mut Rng) -> ([V3; 3], Pose, [V3; 3]) {
    let p = [0, 1, 2].map(|_| V3::new(rng.normal(), rng.normal(), rng.normal()) * 2.0);
    let truth = Pose::new(
        rng.rotation(),
        V3::new(
            rng.uniform_in(-3.0, 3.0),
            rng.uniform_in(-3.0, 3.0),
            rng.uniform_in(5.0, 15.0),
        ),
    );
    let q = p.map(|x| truth.transform(&x));
    (p, truth, q)
}

/// A unit vector perpendicular to `n`.
fn perpendicular(rng: &mut Rng, n: &V3) -> V3 {
    let u = rng.unit_vector();
    (u - n * u.dot(n)).normalize()
}

/// Rays in parallel planes of normal `n` through the points `q`: in-plane random directions, origins behind.
fn parallel_plane_rays(rng: &mut Rng, q: &[V3; 3], n: &V3) -> ([V3; 3], [V3; 3]) {
    let v = [0, 1, 2].map(|_| perpendicular(rng, n));
    let c = [0, 1, 2].map(|k| q[k] - v[k] * rng.uniform_in(1.0, 10.0));
    (c, v)
}

/// A linear pushbroom device through the points `q`: view planes of normal `n`, origins on the line `c0 + l m`
/// where it crosses each point's view plane.
fn pushbroom_rays(q: &[V3; 3], n: &V3, c0: &V3, m: &V3) -> ([V3; 3], [V3; 3]) {
    let c = [0, 1, 2].map(|k| c0 + m * (n.dot(&(q[k] - c0)) / n.dot(m)));
    let v = [0, 1, 2].map(|k| (q[k] - c[k]).normalize());
    (c, v)
}

/// Every pose of `a` has a twin in `b` (within `tol`).
fn contained(a: &[Pose], b: &[Pose], tol: f64) -> bool {
    a.iter()
        .all(|p| b.iter().any(|q| rotation_or_translation_error(p, q) < tol))
}

/// The general eighth-order path on the same triple: whether it finds the truth (to 1e-9), and whether its
/// solutions are those of the special case (both ways, to 1e-6).
fn general_path(
    p: &[V3; 3],
    rays: (&[V3; 3], &[V3; 3]),
    truth: &Pose,
    poses: &[Pose],
) -> (bool, bool) {
    let (general, _) = np3p_with_case(p, rays, Np3pCase::General).unwrap();
    let found = best_rotation_or_translation_error(truth, &general) < 1e-9;
    let same = contained(poses, &general, 1e-6) && contained(&general, poses, 1e-6);
    (found, same)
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
    assert!(
        best_rotation_or_translation_error(&truth, &poses) < 1e-9,
        "{poses:?}"
    );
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
    assert!(
        best_rotation_or_translation_error(&truth, &poses) < 1e-9,
        "{poses:?}"
    );
    // Parallel planes: every direction in the x-y plane, origins at different heights.
    let origins = [0, 1, 2].map(|k| V3::new(-1.0 - k as f64, 0.5 * k as f64, q[k].z));
    let dirs = [0, 1, 2].map(|k| (q[k] - origins[k]).normalize());
    let (poses, g) = np3p_reporting(&pts, (&origins, &dirs));
    assert!(matches!(g, Geometry3::ParallelPlanes { .. }), "{g:?}");
    assert!(
        best_rotation_or_translation_error(&truth, &poses) < 1e-9,
        "{poses:?}"
    );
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

#[test]
fn parallel_planes_recover_the_truth_and_agree_with_the_general_path() {
    let mut rng = Rng::new(31);
    let (mut agree, mut general_found) = (0, 0);
    for i in 0..INSTANCES {
        let (p, truth, q) = random_problem(&mut rng);
        let n = rng.unit_vector();
        let (c, v) = parallel_plane_rays(&mut rng, &q, &n);
        let (poses, g) = np3p_reporting(&p, (&c, &v));
        assert!(
            matches!(g, Geometry3::ParallelPlanes { .. }),
            "instance {i}: {g:?}"
        );
        assert!(
            poses.len() <= 4,
            "instance {i}: {} solutions from a quartic",
            poses.len()
        );
        let e = best_rotation_or_translation_error(&truth, &poses);
        assert!(e < 1e-9, "instance {i}: best error {e:e} among {poses:?}");
        let (forced, _) = np3p_with_case(&p, (&c, &v), Np3pCase::ParallelPlanes).unwrap();
        assert_eq!(forced.len(), poses.len());
        let (found, same) = general_path(&p, (&c, &v), &truth, &poses);
        general_found += usize::from(found);
        agree += usize::from(same);
    }
    assert_eq!(
        general_found, INSTANCES,
        "the general path missed the truth"
    );
    assert_eq!(agree, INSTANCES, "different solution sets");
}

#[test]
fn linear_pushbroom_recovers_the_truth_and_agrees_with_the_general_path() {
    let mut rng = Rng::new(32);
    let (mut agree, mut general_found) = (0, 0);
    for i in 0..INSTANCES {
        let (p, truth, q) = random_problem(&mut rng);
        let n = rng.unit_vector();
        // The line of motion at 0-60 deg from the planes' normal, through a point near the device's origin.
        let tilt = rng.uniform_in(0.0, 60f64.to_radians());
        let m = (n * tilt.cos() + perpendicular(&mut rng, &n) * tilt.sin()).normalize();
        let c0 = V3::new(rng.normal(), rng.normal(), rng.normal());
        let (c, v) = pushbroom_rays(&q, &n, &c0, &m);
        let (poses, g) = np3p_reporting(&p, (&c, &v));
        assert!(
            matches!(g, Geometry3::LinearPushbroom { .. }),
            "instance {i}: {g:?}"
        );
        assert!(poses.len() <= 4, "instance {i}: {} solutions", poses.len());
        let e = best_rotation_or_translation_error(&truth, &poses);
        assert!(e < 1e-9, "instance {i}: best error {e:e} among {poses:?}");
        let (forced, _) = np3p_with_case(&p, (&c, &v), Np3pCase::LinearPushbroom).unwrap();
        assert_eq!(forced.len(), poses.len());
        // A pushbroom is a parallel-plane device: that solver gives the same poses.
        let (planes, _) = np3p_with_case(&p, (&c, &v), Np3pCase::ParallelPlanes).unwrap();
        assert!(contained(&poses, &planes, 1e-8) && contained(&planes, &poses, 1e-8));
        let (found, same) = general_path(&p, (&c, &v), &truth, &poses);
        general_found += usize::from(found);
        agree += usize::from(same);
    }
    assert_eq!(
        general_found, INSTANCES,
        "the general path missed the truth"
    );
    assert_eq!(agree, INSTANCES, "different solution sets");
}

#[test]
fn special_cases_are_detected_and_forced_cases_checked() {
    let mut rng = Rng::new(33);
    let (p, _, q) = random_problem(&mut rng);
    let n = V3::z();
    // General rays: no special case, and the special solvers refuse them.
    let v = [0, 1, 2].map(|_| rng.unit_vector());
    let c = [0, 1, 2].map(|k| q[k] - v[k] * 3.0);
    assert_eq!(classify3(&p, &c, &v), Geometry3::General);
    for case in [
        Np3pCase::ParallelPlanes,
        Np3pCase::LinearPushbroom,
        Np3pCase::Perspective,
        Np3pCase::PartiallyParallel,
    ] {
        let err = np3p_with_case(&p, (&c, &v), case).unwrap_err().to_string();
        assert!(
            err.contains(case.name()) && err.contains("general"),
            "{err}"
        );
    }
    // Rays in parallel planes with origins anywhere: Case 3, and not a pushbroom.
    let (c, v) = parallel_plane_rays(&mut rng, &q, &n);
    match classify3(&p, &c, &v) {
        Geometry3::ParallelPlanes { normal } => assert!(normal.cross(&n).norm() < 1e-12),
        g => panic!("{g:?}"),
    }
    assert!(np3p_with_case(&p, (&c, &v), Np3pCase::LinearPushbroom).is_err());
    // A pushbroom: its normal and its line of motion.
    let m = V3::new(0.3, 0.0, 1.0).normalize();
    let (c, v) = pushbroom_rays(&q, &n, &V3::zeros(), &m);
    match classify3(&p, &c, &v) {
        Geometry3::LinearPushbroom { normal, motion } => {
            assert!(normal.cross(&n).norm() < 1e-12);
            assert!(motion.cross(&m).norm() < 1e-12);
        }
        g => panic!("{g:?}"),
    }
    // Origins moved along their rays off the line: parallel planes again.
    let c_off = [c[0], c[1] + v[1] * 0.7, c[2]];
    assert!(matches!(
        classify3(&p, &c_off, &v),
        Geometry3::ParallelPlanes { .. }
    ));
    // Names round-trip; a bad name is an input error.
    for case in Np3pCase::ALL {
        assert_eq!(Np3pCase::from_name(case.name()).unwrap(), *case);
    }
    assert!(Np3pCase::from_name("fisheye").is_err());
}

#[test]
fn solve_gpnp_np3p_reports_and_forces_the_case() {
    let mut rng = Rng::new(34);
    let (p, truth, q) = random_problem(&mut rng);
    let m = V3::new(0.0, 0.4, 1.0).normalize();
    let (c, v) = pushbroom_rays(&q, &V3::z(), &V3::new(0.5, 0.0, 0.0), &m);
    let rays = Rays::new(c.to_vec(), v.to_vec()).unwrap();
    let found = solve_gpnp(&p, &rays, GpnpMethod::Np3p, &GpnpOptions::default()).unwrap();
    let geometry = format!("{:?}", stat(&found[0].stats, "geometry").unwrap());
    assert!(geometry.contains("linear pushbroom"), "{geometry}");
    let poses: Vec<Pose> = found.iter().map(|s| s.pose).collect();
    assert!(best_rotation_or_translation_error(&truth, &poses) < 1e-9);
    for case in [Np3pCase::General, Np3pCase::ParallelPlanes] {
        let options = GpnpOptions {
            np3p_case: case,
            ..GpnpOptions::default()
        };
        let forced = solve_gpnp(&p, &rays, GpnpMethod::Np3p, &options).unwrap();
        let poses: Vec<Pose> = forced.iter().map(|s| s.pose).collect();
        assert!(
            best_rotation_or_translation_error(&truth, &poses) < 1e-9,
            "{case:?}"
        );
    }
    let options = GpnpOptions {
        np3p_case: Np3pCase::Perspective,
        ..GpnpOptions::default()
    };
    assert!(solve_gpnp(&p, &rays, GpnpMethod::Np3p, &options).is_err());
}
