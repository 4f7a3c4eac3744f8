//! `auto` on the crane paper's protocol (Wang & Zhao 2019, Section V.A, through `sim::wang_zhao_scene`): the
//! bad-pose rates at n = 4, the accuracy at n >= 6 against LM started from the truth, the correct-pose rate over
//! attitude angles, and the ambiguity flag. Every statistic is over the same seeded scenes for every estimator.
//! The fast path `auto` takes first is tested in `auto_fast_path.rs`.

use resect_core::camera::CameraModel;
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::metrics::attitude_error_deg;
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::sim::{wang_zhao_scene, CentralScene};

struct Outcome {
    auto_att: f64,
    truth_att: f64,
    ambiguous: bool,
}

fn run(s: &CentralScene, sigma: f64) -> Outcome {
    let options = SolveOptions {
        noise_sigma: Some(sigma),
        ..SolveOptions::default()
    };
    let cam = s.camera;
    let obs = Some((&cam as &dyn CameraModel, s.pixels.as_slice()));
    let sol = solve_pnp(&s.object_points, &s.bearings(), Method::Auto, &options, obs).unwrap();
    let truth = refine_reprojection(
        &s.pose_true,
        &s.object_points,
        &s.pixels,
        &cam,
        &LmOptions::default(),
    );
    Outcome {
        auto_att: attitude_error_deg(&s.pose_true.rotation, &sol.pose.rotation),
        truth_att: attitude_error_deg(&s.pose_true.rotation, &truth.pose.rotation),
        ambiguous: sol.ambiguous,
    }
}

fn outcomes(
    n: usize,
    sigma: f64,
    coplanar: bool,
    tilt: Option<f64>,
    trials: u64,
    seed: u64,
) -> Vec<Outcome> {
    (0..trials)
        .map(|k| {
            run(
                &wang_zhao_scene(n, sigma, coplanar, tilt, seed + k).unwrap(),
                sigma,
            )
        })
        .collect()
}

fn rate(v: &[Outcome], f: impl Fn(&Outcome) -> bool) -> f64 {
    v.iter().filter(|o| f(o)).count() as f64 / v.len() as f64
}

#[test]
fn four_points_three_pixels_bad_pose_rates() {
    for (coplanar, bound) in [(false, 0.020), (true, 0.198)] {
        let v = outcomes(4, 3.0, coplanar, None, 1000, 7_000_000);
        let bad = rate(&v, |o| o.auto_att >= 10.0);
        let bad_truth = rate(&v, |o| o.truth_att >= 10.0);
        println!("coplanar={coplanar}: auto bad {bad:.3}, LM from truth bad {bad_truth:.3}");
        assert!(bad <= bound, "coplanar={coplanar}: {bad}");
    }
}

#[test]
fn six_points_and_more_match_lm_from_the_truth() {
    for coplanar in [false, true] {
        for n in [6, 10, 15] {
            let v = outcomes(n, 3.0, coplanar, None, 300, 8_000_000 + n as u64);
            let auto: f64 = v.iter().map(|o| o.auto_att).sum::<f64>() / v.len() as f64;
            let truth: f64 = v.iter().map(|o| o.truth_att).sum::<f64>() / v.len() as f64;
            let elsewhere = v
                .iter()
                .filter(|o| (o.auto_att - o.truth_att).abs() > 1.0)
                .count();
            println!(
                "coplanar={coplanar} n={n}: mean e_att auto {auto:.4}, LM from truth {truth:.4}; \
                 scenes in another minimum {elsewhere}"
            );
            if coplanar {
                // The planar ambiguity: on a few scenes another minimum has a lower reprojection error than the
                // one LM from the truth reaches; no estimator without prior knowledge can tell (they are flagged
                // `ambiguous`). Require the rest to agree and the share of such scenes to stay small.
                assert!(
                    elsewhere * 100 <= 3 * v.len(),
                    "coplanar n={n}: {elsewhere} scenes"
                );
                let same: Vec<&Outcome> = v
                    .iter()
                    .filter(|o| (o.auto_att - o.truth_att).abs() <= 1.0)
                    .collect();
                let a: f64 = same.iter().map(|o| o.auto_att).sum::<f64>() / same.len() as f64;
                let t: f64 = same.iter().map(|o| o.truth_att).sum::<f64>() / same.len() as f64;
                assert!((a / t - 1.0).abs() <= 0.01, "coplanar n={n}: {a} vs {t}");
            } else {
                assert!(
                    (auto / truth - 1.0).abs() <= 0.01,
                    "n={n}: {auto} vs {truth}"
                );
            }
        }
    }
}

#[test]
fn correct_pose_rate_over_attitude_angles() {
    for tilt in (0..=80).step_by(10) {
        let v = outcomes(4, 2.0, false, Some(tilt as f64), 1000, 9_000_000 + tilt);
        let auto = rate(&v, |o| o.auto_att < 5.0);
        let truth = rate(&v, |o| o.truth_att < 5.0);
        println!("tilt {tilt}: correct auto {auto:.3}, LM from truth {truth:.3}");
        assert!(
            truth - auto <= 0.005 + 1e-12,
            "tilt {tilt}: {auto} vs {truth}"
        );
    }
}

#[test]
fn coplanar_four_point_ambiguity_flags_the_bad_poses() {
    let v = outcomes(4, 3.0, true, None, 1000, 10_000_000);
    let bad: Vec<&Outcome> = v.iter().filter(|o| o.auto_att >= 10.0).collect();
    let good: Vec<&Outcome> = v.iter().filter(|o| o.auto_att < 10.0).collect();
    let flagged_bad = bad.iter().filter(|o| o.ambiguous).count() as f64 / bad.len() as f64;
    let flagged_good = good.iter().filter(|o| o.ambiguous).count() as f64 / good.len() as f64;
    println!(
        "bad {}: flagged {flagged_bad:.3}; good {}: flagged {flagged_good:.3}",
        bad.len(),
        good.len()
    );
    assert!(!bad.is_empty() && flagged_bad >= 0.80, "{flagged_bad}");
    assert!(flagged_good <= 0.30, "{flagged_good}");
}
