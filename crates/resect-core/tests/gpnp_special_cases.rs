//! The closed-form special cases of Chen & Chang 2004, Section 3.2, Cases 3 (parallel planes) and 4 (linear
//! pushbroom): the true pose among the solutions on random noise-free instances, detection, the forced cases,
//! and agreement with the general eighth-order path.

use nalgebra::Vector3;
use resect_core::camera::Rays;
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::gpnp::np3p::{np3p_reporting, np3p_with_case, Np3pCase};
use resect_core::gpnp::special_cases::{classify3, Geometry3};
use resect_core::pose::{rotation_angle, Pose};
use resect_core::rng::Rng;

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

fn error(truth: &Pose, p: &Pose) -> f64 {
    let rot = rotation_angle(&truth.rotation, &p.rotation);
    let tr = (truth.translation - p.translation).norm() / truth.translation.norm();
    rot.max(tr)
}

fn best(truth: &Pose, poses: &[Pose]) -> f64 {
    poses
        .iter()
        .map(|p| error(truth, p))
        .fold(f64::INFINITY, f64::min)
}

/// Every pose of `a` has a twin in `b` (within `tol`).
fn contained(a: &[Pose], b: &[Pose], tol: f64) -> bool {
    a.iter().all(|p| b.iter().any(|q| error(p, q) < tol))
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
        let e = best(&truth, &poses);
        assert!(e < 1e-9, "instance {i}: best error {e:e} among {poses:?}");
        let (forced, _) = np3p_with_case(&p, (&c, &v), Np3pCase::ParallelPlanes).unwrap();
        assert_eq!(forced.len(), poses.len());
        let (general, _) = np3p_with_case(&p, (&c, &v), Np3pCase::General).unwrap();
        if best(&truth, &general) < 1e-9 {
            general_found += 1;
        }
        if contained(&poses, &general, 1e-6) && contained(&general, &poses, 1e-6) {
            agree += 1;
        }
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
        let e = best(&truth, &poses);
        assert!(e < 1e-9, "instance {i}: best error {e:e} among {poses:?}");
        let (forced, _) = np3p_with_case(&p, (&c, &v), Np3pCase::LinearPushbroom).unwrap();
        assert_eq!(forced.len(), poses.len());
        // A pushbroom is a parallel-plane device: that solver gives the same poses.
        let (planes, _) = np3p_with_case(&p, (&c, &v), Np3pCase::ParallelPlanes).unwrap();
        assert!(contained(&poses, &planes, 1e-8) && contained(&planes, &poses, 1e-8));
        let (general, _) = np3p_with_case(&p, (&c, &v), Np3pCase::General).unwrap();
        if best(&truth, &general) < 1e-9 {
            general_found += 1;
        }
        if contained(&poses, &general, 1e-6) && contained(&general, &poses, 1e-6) {
            agree += 1;
        }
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
    let geometry = found[0]
        .stats
        .iter()
        .find(|(k, _)| *k == "geometry")
        .map(|(_, v)| format!("{v:?}"))
        .unwrap();
    assert!(geometry.contains("linear pushbroom"), "{geometry}");
    let poses: Vec<Pose> = found.iter().map(|s| s.pose).collect();
    assert!(best(&truth, &poses) < 1e-9);
    for case in [Np3pCase::General, Np3pCase::ParallelPlanes] {
        let options = GpnpOptions {
            np3p_case: case,
            ..GpnpOptions::default()
        };
        let forced = solve_gpnp(&p, &rays, GpnpMethod::Np3p, &options).unwrap();
        let poses: Vec<Pose> = forced.iter().map(|s| s.pose).collect();
        assert!(best(&truth, &poses) < 1e-9, "{case:?}");
    }
    let options = GpnpOptions {
        np3p_case: Np3pCase::Perspective,
        ..GpnpOptions::default()
    };
    assert!(solve_gpnp(&p, &rays, GpnpMethod::Np3p, &options).is_err());
}
