//! Generalized PnP solvers (Chen & Chang 2004) on noise-free simulator scenes, and the entry point's handling of
//! degenerate input.

use nalgebra::Vector3;
use resect_core::camera::Rays;
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::pose::rotation_angle;
use resect_core::sim::chen_chang_scene;
use resect_core::ErrorKind;

mod common;
use common::rotation_or_translation_error;

type V3 = Vector3<f64>;

fn noise_free_worst(
    method: GpnpMethod,
    options: &GpnpOptions,
    devices: u64,
) -> Vec<(usize, f64, usize)> {
    let mut out = Vec::new();
    for n in [4usize, 6, 10, 50] {
        let (mut worst, mut failures) = (0.0f64, 0usize);
        for seed in 0..devices {
            let w = 140.0 * (seed + 1) as f64 / devices as f64;
            let s = chen_chang_scene(n, w, 0.0, (10.0, 500.0), 1000 * n as u64 + seed).unwrap();
            let sol = solve_gpnp(&s.object_points, &s.rays, method, options)
                .unwrap_or_else(|e| panic!("{method} n={n} seed={seed}: {e}"));
            let e = rotation_or_translation_error(&s.pose_true, &sol[0].pose);
            assert!(sol[0].point_to_ray_rms.is_finite() && sol[0].angular_rms_rad.is_finite());
            if e > 1e-8 {
                failures += 1;
            }
            if e > 1e-8 && failures <= 3 {
                println!(
                    "  {method} n={n} seed={seed} error {e:.2e} iterations {} converged {}",
                    sol[0].iterations, sol[0].converged
                );
            }
            worst = worst.max(e);
        }
        out.push((n, worst, failures));
    }
    println!("{method}: (n, worst error, failures over {devices} devices) {out:?}");
    out
}

fn assert_exact(method: GpnpMethod, options: &GpnpOptions) {
    let report = noise_free_worst(method, options, 500);
    assert!(report.iter().all(|r| r.2 == 0), "{method}: {report:?}");
}

#[test]
fn auto_is_exact_on_noise_free_scenes() {
    assert_exact(GpnpMethod::Auto, &GpnpOptions::default());
}

#[test]
fn chen_chang_is_exact_on_noise_free_scenes() {
    assert_exact(GpnpMethod::ChenChang, &GpnpOptions::default());
}

#[test]
fn icp_is_exact_on_noise_free_scenes() {
    assert_exact(GpnpMethod::Icp, &GpnpOptions::default());
}

#[test]
fn gauss_newton_is_exact_on_noise_free_scenes() {
    assert_exact(GpnpMethod::GaussNewton, &GpnpOptions::default());
}

#[test]
fn levenberg_marquardt_is_exact_on_noise_free_scenes() {
    assert_exact(GpnpMethod::LevenbergMarquardt, &GpnpOptions::default());
}

#[test]
fn chen_chang_init_with_exact_triples_is_exact_on_noise_free_scenes() {
    let mut options = GpnpOptions::default();
    options.init.exact_triples = true;
    assert_exact(GpnpMethod::ChenChangInit, &options);
    // The perspective approximation of the paper is an approximation: report how far it lands.
    let approx = noise_free_worst(GpnpMethod::ChenChangInit, &GpnpOptions::default(), 100);
    assert!(approx.iter().all(|r| r.1.is_finite()));
}

#[test]
fn results_do_not_depend_on_units() {
    let s = chen_chang_scene(10, 60.0, 0.5, (10.0, 500.0), 77).unwrap();
    let k = 1e4;
    let pts: Vec<V3> = s
        .object_points
        .iter()
        .map(|p| p * k + V3::new(3e6, -2e6, 5e5))
        .collect();
    let rays = Rays::new(
        s.rays.origins.iter().map(|c| c * k).collect(),
        s.rays.directions.clone(),
    )
    .unwrap();
    for method in [
        GpnpMethod::Auto,
        GpnpMethod::ChenChang,
        GpnpMethod::LevenbergMarquardt,
    ] {
        let a = solve_gpnp(&s.object_points, &s.rays, method, &GpnpOptions::default()).unwrap();
        let b = solve_gpnp(&pts, &rays, method, &GpnpOptions::default()).unwrap();
        let angle = rotation_angle(&a[0].pose.rotation, &b[0].pose.rotation);
        // ICP stops on a relative decrease, which rounding can move by one iteration.
        let tol = if method == GpnpMethod::ChenChang {
            1e-7
        } else {
            1e-9
        };
        assert!(angle < tol, "{method}: {angle}");
        let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(y.abs());
        let ra = rel(a[0].angular_rms_rad, b[0].angular_rms_rad);
        let rd = rel(a[0].point_to_ray_rms * k, b[0].point_to_ray_rms);
        // The angular error is not what ICP minimizes: it moves to first order with ICP's stopping point.
        let tol_rms = if method == GpnpMethod::ChenChang {
            1e-5
        } else {
            1e-8
        };
        assert!(ra < tol_rms && rd < tol_rms, "{method}: {ra} {rd}");
    }
}

#[test]
fn np3p_method_returns_every_solution_and_names_round_trip() {
    let s = chen_chang_scene(3, 60.0, 0.0, (10.0, 500.0), 5).unwrap();
    let sols = solve_gpnp(
        &s.object_points,
        &s.rays,
        GpnpMethod::Np3p,
        &GpnpOptions::default(),
    )
    .unwrap();
    assert!(sols
        .iter()
        .any(|x| rotation_or_translation_error(&s.pose_true, &x.pose) < 1e-8));
    assert!(sols.iter().all(|x| x.angular_rms_rad < 1e-8));
    // Three points fit up to 8 poses exactly: auto refuses them (np3p returns them all).
    let e = solve_gpnp(
        &s.object_points,
        &s.rays,
        GpnpMethod::Auto,
        &GpnpOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input, "{e}");
    assert!(e.to_string().contains("at least 4"), "{e}");
    for m in GpnpMethod::ALL {
        assert_eq!(GpnpMethod::from_name(m.name()).unwrap(), *m);
    }
    assert!(GpnpMethod::from_name("nope").is_err());
}

#[test]
fn degenerate_input_gives_clear_errors() {
    let s = chen_chang_scene(8, 60.0, 0.0, (10.0, 500.0), 3).unwrap();
    let opts = GpnpOptions::default();
    for method in GpnpMethod::ALL
        .iter()
        .copied()
        .filter(|m| *m != GpnpMethod::Np3p)
    {
        // Collinear points.
        let line: Vec<V3> = (0..8).map(|i| V3::new(1.0, 2.0, 3.0) * i as f64).collect();
        let e = solve_gpnp(&line, &s.rays, method, &opts).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Degenerate, "{e}");
        assert!(e.to_string().contains("collinear"), "{e}");
        // All rays parallel.
        let par = Rays {
            origins: s.rays.origins.clone(),
            directions: vec![V3::new(0.0, 0.6, 0.8); 8],
        };
        let e = solve_gpnp(&s.object_points, &par, method, &opts).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Degenerate, "{e}");
        assert!(e.to_string().contains("parallel"), "{e}");
        // A noise sigma that is not a positive number.
        for sigma in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            let o = GpnpOptions {
                noise_sigma: Some(sigma),
                ..GpnpOptions::default()
            };
            let e = solve_gpnp(&s.object_points, &s.rays, method, &o).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::Input, "{e}");
            assert!(e.to_string().contains("noise_sigma"), "{e}");
        }
        // NaN in a point, in an origin, in a direction; a zero direction.
        let mut bad = s.object_points.clone();
        bad[2].y = f64::NAN;
        assert_eq!(
            solve_gpnp(&bad, &s.rays, method, &opts).unwrap_err().kind(),
            ErrorKind::Input
        );
        let mut r = s.rays.clone();
        r.origins[1].z = f64::INFINITY;
        assert_eq!(
            solve_gpnp(&s.object_points, &r, method, &opts)
                .unwrap_err()
                .kind(),
            ErrorKind::Input
        );
        let mut r = s.rays.clone();
        r.directions[4] = V3::new(f64::NAN, 0.0, 1.0);
        assert_eq!(
            solve_gpnp(&s.object_points, &r, method, &opts)
                .unwrap_err()
                .kind(),
            ErrorKind::Input
        );
        let mut r = s.rays.clone();
        r.directions[4] = V3::zeros();
        assert_eq!(
            solve_gpnp(&s.object_points, &r, method, &opts)
                .unwrap_err()
                .kind(),
            ErrorKind::Input
        );
        // Mismatched counts.
        let e = solve_gpnp(&s.object_points[..7], &s.rays, method, &opts).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Input);
        assert!(e.to_string().contains("7 points"), "{e}");
        let r = Rays {
            origins: s.rays.origins[..5].to_vec(),
            directions: s.rays.directions.clone(),
        };
        assert_eq!(
            solve_gpnp(&s.object_points, &r, method, &opts)
                .unwrap_err()
                .kind(),
            ErrorKind::Input
        );
        // Too few points.
        let r = Rays::new(
            s.rays.origins[..2].to_vec(),
            s.rays.directions[..2].to_vec(),
        )
        .unwrap();
        assert_eq!(
            solve_gpnp(&s.object_points[..2], &r, method, &opts)
                .unwrap_err()
                .kind(),
            ErrorKind::Input
        );
    }
    let e = solve_gpnp(&s.object_points, &s.rays, GpnpMethod::Np3p, &opts).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
    // Coincident points.
    let same = vec![V3::new(1.0, 1.0, 1.0); 8];
    assert!(solve_gpnp(&same, &s.rays, GpnpMethod::Auto, &opts).is_err());
}
