//! Tests of the Wang & Zhao internals.

use super::*;
use crate::pose::rotation_angle;
use crate::rng::Rng;

#[test]
fn g_columns_flip_the_paper_angles() {
    let mut rng = Rng::new(5);
    for _ in 0..20 {
        let angles = [
            rng.uniform_in(-1.2, 1.2),
            rng.uniform_in(-1.2, 1.2),
            rng.uniform_in(-3.0, 3.0),
        ];
        let r = photo_from_cv(&matrix_from_euler_yxz(angles));
        let [a, b, g] = angles;
        for (cand, col) in g_candidates(&r)
            .iter()
            .zip([[-a, -b, g], [-a, b, g], [a, -b, g]])
        {
            let got = euler_yxz_from_matrix(&photo_from_cv(cand));
            for k in 0..3 {
                assert!((got[k] - col[k]).abs() < 1e-9, "{got:?} vs {col:?}");
            }
        }
    }
}

#[test]
fn the_truth_is_a_fixed_point_with_zero_objective() {
    let mut rng = Rng::new(8);
    let pose = Pose::new(rng.rotation(), Vector3::new(0.1, -0.2, 8.0));
    let points: Vec<Vector3<f64>> = (0..6).map(|_| rng.unit_vector() * 2.0).collect();
    let bearings: Vec<Vector3<f64>> = points.iter().map(|p| pose.transform(p)).collect();
    let (e, at) = objective_at(&points, &bearings, &pose.rotation).unwrap();
    assert!(e < 1e-24, "{e}");
    assert!((at.translation - pose.translation).norm() < 1e-12);
    let problem = Problem::new(&points, &bearings).unwrap();
    let r = problem.attitude(&pose).unwrap();
    assert!(rotation_angle(&r, &pose.rotation) < 1e-12);
}

#[test]
fn degenerate_input_gives_no_pose() {
    let p = vec![Vector3::new(1.0, 0.0, 0.0); 4];
    let b = vec![Vector3::z(); 4];
    assert!(wang_zhao(&p, &b, &WangZhaoOptions::default()).0.is_empty());
    assert!(wang_zhao(&p[..2], &b[..2], &WangZhaoOptions::default())
        .0
        .is_empty());
}
