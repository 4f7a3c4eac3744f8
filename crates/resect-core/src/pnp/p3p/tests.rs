//! Tests of the Lambda Twist internals (cubic roots, the pose set, one known triple).

use super::*;
use crate::pose::rotation_angle;
use crate::rng::Rng;

#[test]
fn cubic_roots_are_found() {
    // (x - 1)(x - 2)(x + 3) = x^3 - 7x + 6
    let (m, r, n) = real_cubic_roots(1.0, 0.0, -7.0, 6.0);
    assert_eq!(n, 3);
    let mut r = r.map(|x| polish_cubic_root(x, &m));
    r.sort_by(f64::total_cmp);
    assert!((r[0] + 3.0).abs() < 1e-14 && (r[1] - 1.0).abs() < 1e-14 && (r[2] - 2.0).abs() < 1e-14);
    // (x - 2)(x^2 + 1)
    let (m, r, n) = real_cubic_roots(2.0, -4.0, 2.0, -4.0);
    assert_eq!(n, 1);
    assert!((polish_cubic_root(r[0], &m) - 2.0).abs() < 1e-14);
}

#[test]
fn pose_set_holds_at_most_four() {
    let mut s = PoseSet::new();
    assert!(s.is_empty());
    for _ in 0..4 {
        assert!(s.push(Pose::identity()));
    }
    assert!(!s.push(Pose::identity()));
    assert_eq!(s.len(), 4);
    assert_eq!(s.into_iter().count(), 4);
}

#[test]
fn known_triple_is_solved() {
    let mut rng = Rng::new(11);
    let pose = Pose::new(rng.rotation(), Vector3::new(0.1, -0.2, 5.0));
    let pts = [
        Vector3::new(1.0, 0.0, 0.2),
        Vector3::new(-0.5, 0.8, 0.0),
        Vector3::new(-0.3, -0.9, -0.4),
    ];
    let world = pts.map(|p| pose.inverse().transform(&(p + Vector3::new(0.0, 0.0, 5.0))));
    let bearings = world.map(|x| pose.transform(&x).normalize());
    let set = p3p(&world, &bearings);
    assert!(!set.is_empty());
    assert!(set
        .iter()
        .any(|p| rotation_angle(&p.rotation, &pose.rotation) < 1e-10
            && (p.translation - pose.translation).norm() < 1e-9));
}
