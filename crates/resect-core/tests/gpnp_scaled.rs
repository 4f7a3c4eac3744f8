//! The generalized pose with the world's scale unknown (`solve_gpnp_scaled`): exact on noise-free rigs, a scale
//! precision that covers its error, verdicts for a rig too small to see the scale, typed errors.

mod common;

use common::{median, rotation_and_translation_error};
use nalgebra::Vector3;
use resect_core::camera::Rays;
use resect_core::error::{Configuration, Error};
use resect_core::estimate::{ransac_gpnp_scaled, solve_gpnp_scaled, GpnpOptions};
use resect_core::pose::Pose;
use resect_core::rng::Rng;
use resect_core::robust::RansacOptions;

type V3 = Vector3<f64>;

/// A rig of four cameras on a square of side `baseline` (device units) sees `n` points 3-10 units away; the map
/// holds them in its own units, `X_map = (R^T (d - t)) / scale`.
struct Scene {
    points: Vec<V3>,
    rays: Rays,
    pose: Pose,
    scale: f64,
}

fn scene(rng: &mut Rng, n: usize, baseline: f64, noise_rad: f64) -> Scene {
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let pose = Pose::new(
        rng.rotation(),
        V3::new(
            rng.uniform_in(-5.0, 5.0),
            rng.uniform_in(-5.0, 5.0),
            rng.uniform_in(-5.0, 5.0),
        ),
    );
    let scale = 10f64.powf(rng.uniform_in(-1.0, 1.0));
    let (mut points, mut origins, mut directions) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let (a, b) = corners[i % 4];
        let origin = V3::new(a, b, 0.0) * (0.5 * baseline);
        let device = V3::new(
            rng.uniform_in(-4.0, 4.0),
            rng.uniform_in(-4.0, 4.0),
            rng.uniform_in(3.0, 10.0),
        );
        let mut direction = (device - origin).normalize();
        if noise_rad > 0.0 {
            let kick = V3::new(rng.normal(), rng.normal(), rng.normal()) * noise_rad;
            direction = (direction + (kick - direction * direction.dot(&kick))).normalize();
        }
        points.push(pose.rotation.transpose() * (device - pose.translation) / scale);
        origins.push(origin);
        directions.push(direction);
    }
    Scene {
        points,
        rays: Rays {
            origins,
            directions,
        },
        pose,
        scale,
    }
}

#[test]
fn noise_free_poses_and_scales_are_exact() {
    let mut rng = Rng::new(5);
    for &n in &[4, 5, 8, 30] {
        for _ in 0..60 {
            let s = scene(&mut rng, n, 1.0, 0.0);
            let found = solve_gpnp_scaled(&s.points, &s.rays, &GpnpOptions::default()).unwrap();
            let best = &found[0];
            let (er, et) = rotation_and_translation_error(&s.pose, &best.solution.pose);
            assert!(er < 1e-9 && et < 1e-9, "n = {n}: {er:e} rad, {et:e}");
            assert!(
                (best.scale - s.scale).abs() < 1e-9 * s.scale,
                "n = {n}: scale {} against {}",
                best.scale,
                s.scale
            );
            if n > 4 {
                assert!(
                    best.solution.fit_ok,
                    "n = {n}: {:?}",
                    best.solution.warnings
                );
            }
            if n >= 8 {
                assert!(!best.ambiguous, "n = {n}: {:?}", best.solution.warnings);
            }
        }
    }
}

#[test]
fn the_scale_precision_covers_its_error() {
    let mut rng = Rng::new(9);
    let sigma = 1e-3;
    let options = GpnpOptions {
        noise_sigma: Some(sigma),
        ..GpnpOptions::default()
    };
    let (mut within, mut fits, mut relative) = (0, 0, Vec::new());
    let scenes = 200;
    for _ in 0..scenes {
        let s = scene(&mut rng, 20, 2.0, sigma);
        let best = &solve_gpnp_scaled(&s.points, &s.rays, &options).unwrap()[0];
        let std = best.scale_std.unwrap();
        if (best.scale - s.scale).abs() <= 3.0 * std {
            within += 1;
        }
        if best.solution.fit_ok {
            fits += 1;
        }
        relative.push((best.scale - s.scale).abs() / s.scale);
    }
    assert!(
        within >= 190,
        "{within} of {scenes} scale errors within 3 sigma"
    );
    assert!(fits >= 195, "{fits} of {scenes} fit");
    assert!(
        median(&mut relative) < 0.02,
        "median relative scale error {}",
        median(&mut relative)
    );
}

#[test]
fn a_rig_too_small_for_its_scene_leaves_the_scale_ambiguous() {
    let mut rng = Rng::new(13);
    let options = GpnpOptions {
        noise_sigma: Some(1e-3),
        ..GpnpOptions::default()
    };
    let s = scene(&mut rng, 20, 1e-3, 1e-3);
    let best = &solve_gpnp_scaled(&s.points, &s.rays, &options).unwrap()[0];
    assert!(best.ambiguous);
    assert!(
        best.solution.warnings.iter().any(|w| w.contains("scale")),
        "{:?}",
        best.solution.warnings
    );
}

#[test]
fn results_do_not_depend_on_units() {
    let mut rng = Rng::new(17);
    let s = scene(&mut rng, 12, 1.0, 1e-3);
    let a = &solve_gpnp_scaled(&s.points, &s.rays, &GpnpOptions::default()).unwrap()[0];
    let km: Vec<V3> = s.points.iter().map(|p| p * 1e-3).collect();
    let b = &solve_gpnp_scaled(&km, &s.rays, &GpnpOptions::default()).unwrap()[0];
    assert!(
        (b.scale / a.scale / 1e3 - 1.0).abs() < 1e-9,
        "{}",
        b.scale / a.scale / 1e3 - 1.0
    );
    let (er, et) = rotation_and_translation_error(&a.solution.pose, &b.solution.pose);
    assert!(er < 1e-9 && et < 1e-9, "{er:e} {et:e}");
}

#[test]
fn bad_input_gives_typed_errors() {
    let mut rng = Rng::new(21);
    let s = scene(&mut rng, 6, 1.0, 0.0);
    let three = solve_gpnp_scaled(
        &s.points[..3],
        &Rays {
            origins: s.rays.origins[..3].to_vec(),
            directions: s.rays.directions[..3].to_vec(),
        },
        &GpnpOptions::default(),
    );
    assert!(
        matches!(
            three,
            Err(Error::TooFewPoints {
                required: 4,
                actual: 3,
                ..
            })
        ),
        "{three:?}"
    );
    let central = Rays {
        origins: vec![V3::new(0.3, 0.0, 0.0); 6],
        directions: s.rays.directions.clone(),
    };
    let e = solve_gpnp_scaled(&s.points, &central, &GpnpOptions::default());
    assert!(
        matches!(
            e,
            Err(Error::DegenerateConfiguration {
                configuration: Configuration::CentralRays
            })
        ),
        "{e:?}"
    );
    let mut nan = s.points.clone();
    nan[2].y = f64::NAN;
    assert!(solve_gpnp_scaled(&nan, &s.rays, &GpnpOptions::default()).is_err());
}

#[test]
fn ransac_recovers_the_inliers_and_the_scale_at_half_outliers() {
    let mut rng = Rng::new(23);
    let sigma = 5e-4;
    for _ in 0..5 {
        let mut s = scene(&mut rng, 120, 1.5, sigma);
        let outlier: Vec<bool> = (0..120).map(|i| i % 2 == 1).collect();
        for (i, d) in s.rays.directions.iter_mut().enumerate() {
            if outlier[i] {
                *d = rng.unit_vector();
            }
        }
        let options = RansacOptions {
            threshold: 4.0 * sigma,
            ..RansacOptions::default()
        };
        let gpnp = GpnpOptions {
            noise_sigma: Some(sigma),
            ..GpnpOptions::default()
        };
        let found = ransac_gpnp_scaled(&s.points, &s.rays, &options, &gpnp).unwrap();
        let recovered = (0..120)
            .filter(|&i| !outlier[i] && found.robust.inliers[i])
            .count();
        let wrong = (0..120)
            .filter(|&i| outlier[i] && found.robust.inliers[i])
            .count();
        assert!(
            recovered >= 58 && wrong <= 1,
            "{recovered} inliers, {wrong} outliers kept"
        );
        let e = &found.estimate;
        assert!(
            (e.scale - s.scale).abs() <= 4.0 * e.scale_std.unwrap(),
            "scale {} against {} (std {:?})",
            e.scale,
            s.scale,
            e.scale_std
        );
        assert!(found.robust.fit_ok, "{:?}", found.robust.warnings);
    }
}
