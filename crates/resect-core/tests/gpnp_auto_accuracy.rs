//! The generalized `auto` under direction noise (Chen & Chang 2004, Section 5: W = 50 deg, depths 10-500, noise
//! cone S = 1 and 5 deg): against the angular-error minimum started from the true pose, success rates, and the
//! point-to-ray method of the paper (chen-chang) for comparison; and devices where no triple has a solution.

use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::pose::Pose;
use resect_core::refine::rays::refine_angular;
use resect_core::sim::chen_chang_scene;

mod common;
use common::{median, rotation_deg_and_translation_distance, stat};

#[test]
fn auto_reaches_the_angular_minimum_under_noise() {
    let scenes = 200u64;
    let options = GpnpOptions::default();
    let mut table = Vec::new();
    for s_deg in [1.0, 5.0] {
        for n in [4usize, 6, 10, 50] {
            let (mut auto_rot, mut ref_rot, mut cc_rot) = (Vec::new(), Vec::new(), Vec::new());
            let (mut auto_tr, mut cc_tr) = (Vec::new(), Vec::new());
            let (mut auto_ok, mut ref_ok) = (0usize, 0usize);
            for seed in 0..scenes {
                let s = chen_chang_scene(
                    n,
                    50.0,
                    s_deg,
                    (10.0, 500.0),
                    7_000_000 + 1000 * n as u64 + seed,
                )
                .unwrap();
                let auto =
                    solve_gpnp(&s.object_points, &s.rays, GpnpMethod::Auto, &options).unwrap();
                let reference =
                    refine_angular(&s.pose_true, &s.object_points, &s.rays, &options.lm);
                let cc =
                    solve_gpnp(&s.object_points, &s.rays, GpnpMethod::ChenChang, &options).unwrap();
                let (ar, at) = rotation_deg_and_translation_distance(&s.pose_true, &auto[0].pose);
                let (rr, _) = rotation_deg_and_translation_distance(&s.pose_true, &reference.pose);
                let (cr, ct) = rotation_deg_and_translation_distance(&s.pose_true, &cc[0].pose);
                assert!(
                    auto[0].angular_rms_rad.is_finite() && auto[0].point_to_ray_rms.is_finite()
                );
                auto_ok += usize::from(ar < 1.0);
                ref_ok += usize::from(rr < 1.0);
                auto_rot.push(ar);
                ref_rot.push(rr);
                cc_rot.push(cr);
                auto_tr.push(at);
                cc_tr.push(ct);
            }
            let row = (
                s_deg,
                n,
                median(&mut auto_rot),
                median(&mut ref_rot),
                100.0 * auto_ok as f64 / scenes as f64,
                100.0 * ref_ok as f64 / scenes as f64,
                median(&mut cc_rot),
                median(&mut auto_tr),
                median(&mut cc_tr),
            );
            table.push(row);
        }
    }
    println!("S deg | n | median rot auto | median rot angular-from-truth | success auto % | success from-truth % | median rot chen-chang | median |dt| auto | median |dt| chen-chang");
    for r in &table {
        println!(
            "{:>4} | {:>3} | {:>8.4} | {:>8.4} | {:>5.1} | {:>5.1} | {:>8.4} | {:>8.3} | {:>8.3}",
            r.0, r.1, r.2, r.3, r.4, r.5, r.6, r.7, r.8
        );
    }
    for r in &table {
        assert!(
            r.2 <= 1.02 * r.3,
            "S = {} n = {}: auto median {} vs angular minimum {}",
            r.0,
            r.1,
            r.2,
            r.3
        );
    }
}

/// Noise can leave every triple without an exact or approximated solution (n = 4, S = 3 deg: no candidate from
/// Algorithm 1 nor from the NP3P triples); `auto` then starts from the perspective approximation on all points
/// and still reaches the angular minimum.
#[test]
fn auto_poses_devices_where_no_triple_has_a_solution() {
    let options = GpnpOptions::default();
    // Two devices of the benchmark's (n = 4, S = 3 deg) cell where this happens.
    for seed in [22_041_091u64, 22_041_168] {
        let s = chen_chang_scene(4, 50.0, 3.0, (10.0, 500.0), seed).unwrap();
        let found = solve_gpnp(&s.object_points, &s.rays, GpnpMethod::Auto, &options).unwrap();
        let count = |name: &str| format!("{:?}", stat(&found[0].stats, name).unwrap());
        assert_eq!(
            (count("candidates"), count("np3p_candidates")),
            ("Count(0)".into(), "Count(0)".into())
        );
        assert!(solve_gpnp(&s.object_points, &s.rays, GpnpMethod::ChenChang, &options).is_err());
        let reference = refine_angular(&s.pose_true, &s.object_points, &s.rays, &options.lm);
        let angle = |p: &Pose| {
            let e = resect_core::refine::rays::angular_errors(p, &s.object_points, &s.rays);
            (e.iter().map(|a| a * a).sum::<f64>() / e.len() as f64).sqrt()
        };
        assert!(found[0].angular_rms_rad <= angle(&reference.pose) * (1.0 + 1e-9) + 1e-15);
    }
}
