//! The first-order precision of a `solve_pnp` pose (its covariance) against Monte Carlo: over 2000 noisy copies of a scene (the crane example of
//! Wang & Zhao 2019 Section V.B, and their simulation protocol of Section V.A at n = 6 and n = 20), the predicted
//! standard deviations of the centre and of the angles (alpha beta gamma, omega phi kappa) match the empirical
//! ones within 10%, with the given sigma and with the a-posteriori variance factor; and the 3-sigma interval of
//! the centre holds the truth in at least 99 % of the poses at every n, with or without a given sigma.

use nalgebra::{Vector2, Vector3};
use resect_core::camera::{CameraModel, Photogrammetric};
use resect_core::estimate::precision::{a_posteriori_widening, SigmaSource};
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::pose::Pose;
use resect_core::rng::Rng;
use resect_core::sim::wang_zhao_scene;

mod common;
use common::looking_at;

const COPIES: usize = 2000;
const TOLERANCE: f64 = 0.10;

/// The crane's control points (Table 3, mm) and the camera aimed from Table 4's position at their bounding box's
/// centre with the image's up along +Z (as `resect.crane.aimed_pose`).
fn crane() -> (Vec<Vector3<f64>>, Pose) {
    let pts = vec![
        Vector3::new(-1255.0, -530.0, 20130.0),
        Vector3::new(455.0, 6970.0, 20130.0),
        Vector3::new(23015.0, -530.0, 20130.0),
        Vector3::new(24725.0, 6970.0, 20130.0),
        Vector3::new(455.0, -1030.0, 3050.0),
        Vector3::new(455.0, 8530.0, 3050.0),
    ];
    let c = Vector3::new(44630.3, -44985.8, 1526.5);
    let (lo, hi) = pts.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    (pts, looking_at(c, (lo + hi) * 0.5))
}

/// Mean and standard deviation of each column.
fn column_std(rows: &[[f64; 9]]) -> [f64; 9] {
    let n = rows.len() as f64;
    std::array::from_fn(|k| {
        let mean = rows.iter().map(|r| r[k]).sum::<f64>() / n;
        (rows.iter().map(|r| (r[k] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    })
}

/// The predicted / empirical ratios of the 9 standard deviations (centre x y z, alpha beta gamma, omega phi
/// kappa): with the given sigma, and with the a-posteriori factor (root mean predicted variance).
fn ratios(
    name: &str,
    points: &[Vector3<f64>],
    pose: &Pose,
    camera: &dyn CameraModel,
    sigma: f64,
    seed: u64,
) -> ([f64; 9], [f64; 9]) {
    let exact: Vec<Vector2<f64>> = points
        .iter()
        .map(|p| camera.project(&pose.transform(p)).unwrap())
        .collect();
    let mut rng = Rng::new(seed);
    let (mut estimates, mut given, mut posterior) = (Vec::new(), Vec::new(), Vec::new());
    for trial in 0..COPIES {
        let pixels: Vec<Vector2<f64>> = exact
            .iter()
            .map(|p| p + Vector2::new(rng.normal(), rng.normal()) * sigma)
            .collect();
        let bearings: Vec<_> = pixels
            .iter()
            .map(|p| camera.unproject(p).unwrap())
            .collect();
        let noise_sigma = if trial % 2 == 0 { Some(sigma) } else { None };
        let options = SolveOptions {
            noise_sigma,
            ..SolveOptions::default()
        };
        let sol = solve_pnp(
            points,
            &bearings,
            Method::Auto,
            &options,
            Some((camera, &pixels)),
        )
        .unwrap();
        let p = sol.precision.expect("a precision");
        let c = sol.pose.center();
        // Angles as their differences from the truth's, wrapped to (-180, 180] deg.
        let wrap = |x: f64| (x + 180.0).rem_euclid(360.0) - 180.0;
        let (a, a0) = (sol.pose.euler_yxz(), pose.euler_yxz());
        let (o, o0) = (sol.pose.omega_phi_kappa(), pose.omega_phi_kappa());
        let d = |x: [f64; 3], x0: [f64; 3], k: usize| wrap((x[k] - x0[k]).to_degrees());
        estimates.push([
            c.x,
            c.y,
            c.z,
            d(a, a0, 0),
            d(a, a0, 1),
            d(a, a0, 2),
            d(o, o0, 0),
            d(o, o0, 1),
            d(o, o0, 2),
        ]);
        let sc = p.std_center(&sol.pose);
        let sa = p.std_angles_deg(&sol.pose);
        let so = p.std_omega_phi_kappa_deg(&sol.pose);
        let row = [sc.x, sc.y, sc.z, sa.x, sa.y, sa.z, so.x, so.y, so.z];
        match p.source {
            SigmaSource::Given => {
                assert_eq!(p.sigma, sigma);
                given.push(row)
            }
            SigmaSource::APosteriori => {
                // the variance factor's own spread is allowed for by a widening (Student's t); without it the
                // predicted standard deviations are those of the noise estimated from the residuals
                assert_eq!(p.redundancy, 2 * points.len() - 6);
                let w = a_posteriori_widening(p.redundancy);
                posterior.push(row.map(|v| v / w))
            }
        }
    }
    let empirical = column_std(&estimates);
    let mean_std = |rows: &[[f64; 9]], k: usize| {
        (rows.iter().map(|r| r[k] * r[k]).sum::<f64>() / rows.len() as f64).sqrt()
    };
    let g: [f64; 9] = std::array::from_fn(|k| mean_std(&given, k) / empirical[k]);
    let a: [f64; 9] = std::array::from_fn(|k| mean_std(&posterior, k) / empirical[k]);
    println!("{name}: predicted/empirical, given sigma {g:.3?}");
    println!("{name}: predicted/empirical, a-posteriori {a:.3?}");
    (g, a)
}

fn assert_within(name: &str, (given, posterior): ([f64; 9], [f64; 9])) {
    for (what, r) in [("given", given), ("a-posteriori", posterior)] {
        for (k, v) in r.iter().enumerate() {
            assert!(
                (v - 1.0).abs() <= TOLERANCE,
                "{name} ({what} sigma): component {k} predicted/empirical = {v:.3}"
            );
        }
    }
}

#[test]
fn crane_example_covariance_matches_monte_carlo() {
    let (points, pose) = crane();
    let camera = Photogrammetric::crane_paper();
    assert_within("crane", ratios("crane", &points, &pose, &camera, 0.5, 7));
}

#[test]
fn paper_protocol_covariance_matches_monte_carlo() {
    for (n, seed) in [(6, 11), (20, 12)] {
        let s = wang_zhao_scene(n, 0.0, false, None, seed).unwrap();
        let name = format!("wang-zhao n = {n}");
        let r = ratios(
            &name,
            &s.object_points,
            &s.pose_true,
            &s.camera,
            2.0,
            100 + seed,
        );
        assert_within(&name, r);
    }
}

#[test]
fn the_3_sigma_interval_of_the_centre_holds_the_truth_at_every_n() {
    // without a sigma the noise is estimated from 2n - 6 residuals: at n = 4 from two, and the interval is
    // widened for it (Student's t)
    for n in [4, 5, 6, 10] {
        for given in [false, true] {
            let (mut outside, mut total) = (0, 0);
            for k in 0..300u64 {
                let noise = [0.5, 1.0, 3.0][k as usize % 3];
                let s =
                    wang_zhao_scene(n, noise, false, None, 90_000 + 100 * n as u64 + k).unwrap();
                let options = SolveOptions {
                    noise_sigma: given.then_some(noise),
                    ..SolveOptions::default()
                };
                let obs = Some((&s.camera as &dyn CameraModel, s.pixels.as_slice()));
                let Ok(sol) =
                    solve_pnp(&s.object_points, &s.bearings(), Method::Auto, &options, obs)
                else {
                    continue;
                };
                let truth = s.pose_true.center();
                if resect_core::pose::rotation_angle(&sol.pose.rotation, &s.pose_true.rotation)
                    .to_degrees()
                    > 5.0
                {
                    continue;
                }
                let Some(p) = sol.precision else { continue };
                let std = p.std_center(&sol.pose);
                let c = sol.pose.center();
                for k in 0..3 {
                    total += 1;
                    outside += usize::from((c[k] - truth[k]).abs() > 3.0 * std[k]);
                }
            }
            let share = outside as f64 / total as f64;
            assert!(
                share <= 0.01,
                "n {n}, sigma given {given}: {:.2} % outside 3 sigma",
                100.0 * share
            );
        }
    }
}
