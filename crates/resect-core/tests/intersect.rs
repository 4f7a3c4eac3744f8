//! Forward intersection: exact on noise-free data, the predicted covariance against Monte Carlo (error-free and
//! uncertain poses), the outlier test, generalized rays and the errors.

use nalgebra::{Matrix3, Matrix6, Vector2, Vector3, Vector6};
use resect_core::camera::{CameraModel, Photogrammetric, Pinhole};
use resect_core::pose::{matrix_from_rvec, Pose};
use resect_core::rng::Rng;
use resect_core::triangulation::intersect::{intersect, IntersectOptions, Observed, Sighting};
use resect_core::ErrorKind;

mod common;
use common::looking_at;

fn stations(target: Vector3<f64>) -> Vec<Pose> {
    [
        Vector3::new(40000.0, -40000.0, 2000.0),
        Vector3::new(-15000.0, -45000.0, 1500.0),
        Vector3::new(10000.0, 50000.0, 3000.0),
        Vector3::new(60000.0, 10000.0, 1000.0),
    ]
    .iter()
    .map(|c| looking_at(*c, target))
    .collect()
}

fn pixel_sighting<'a>(
    pose: Pose,
    camera: &'a dyn CameraModel,
    pixel: Vector2<f64>,
    sigma_px: f64,
) -> Sighting<'a> {
    Sighting {
        pose,
        pose_covariance: None,
        observed: Observed::Pixel {
            camera,
            pixel,
            sigma_px,
        },
    }
}

const TARGET: Vector3<f64> = Vector3::new(12000.0, 3000.0, 15000.0);

#[test]
fn noise_free_points_are_exact() {
    let camera = Photogrammetric::crane_paper();
    let poses = stations(TARGET);
    for count in 2..=4 {
        let sightings: Vec<_> = poses[..count]
            .iter()
            .map(|p| {
                pixel_sighting(
                    *p,
                    &camera,
                    camera.project(&p.transform(&TARGET)).unwrap(),
                    0.5,
                )
            })
            .collect();
        let x = intersect(&sightings, &IntersectOptions::default()).unwrap();
        assert!(
            (x.point - TARGET).norm() < 1e-9 * TARGET.norm(),
            "{}",
            x.point
        );
        assert_eq!(x.redundancy, 2 * count - 3);
        assert!(x.outlier.iter().all(|o| !o));
        assert!(x.residuals.iter().all(|r| r.norm() < 1e-6));
    }
}

/// Empirical / predicted standard deviations per axis over `trials` noisy copies.
fn monte_carlo(pose_sigma: Option<Matrix6<f64>>, trials: usize, seed: u64) -> [f64; 3] {
    let camera = Photogrammetric::crane_paper();
    let poses = stations(TARGET);
    let sigma = 0.5;
    let mut rng = Rng::new(seed);
    let chol = pose_sigma.map(|c| c.cholesky().unwrap().l());
    let (mut points, mut predicted) = (Vec::new(), Vector3::zeros());
    let mut chi2 = 0.0;
    for _ in 0..trials {
        let sightings: Vec<_> = poses[..3]
            .iter()
            .map(|truth| {
                let exact = camera.project(&truth.transform(&TARGET)).unwrap();
                let pixel = exact + Vector2::new(rng.normal(), rng.normal()) * sigma;
                // The pose the images were solved with: the truth moved by a draw of its covariance.
                let pose = match &chol {
                    None => *truth,
                    Some(l) => {
                        let d = l * Vector6::from_fn(|_, _| rng.normal());
                        let w = Vector3::new(d[0], d[1], d[2]);
                        let dc = Vector3::new(d[3], d[4], d[5]);
                        Pose::from_center(
                            matrix_from_rvec(&w) * truth.rotation,
                            truth.center() + dc,
                        )
                    }
                };
                Sighting {
                    pose_covariance: pose_sigma,
                    ..pixel_sighting(pose, &camera, pixel, sigma)
                }
            })
            .collect();
        let x = intersect(&sightings, &IntersectOptions::default()).unwrap();
        points.push(x.point);
        predicted += x.covariance.diagonal();
        chi2 += x.chi_square;
    }
    let n = trials as f64;
    let mean = points.iter().sum::<Vector3<f64>>() / n;
    let var = points
        .iter()
        .map(|p| (p - mean).component_mul(&(p - mean)))
        .sum::<Vector3<f64>>()
        / (n - 1.0);
    assert!(
        (chi2 / n - 3.0).abs() < 0.3,
        "mean chi-square {} for redundancy 3",
        chi2 / n
    );
    std::array::from_fn(|k| (predicted[k] / n).sqrt() / var[k].sqrt())
}

#[test]
fn predicted_precision_matches_monte_carlo() {
    let ratios = monte_carlo(None, 2000, 5);
    println!("error-free poses: predicted/empirical {ratios:.3?}");
    assert!(ratios.iter().all(|r| (r - 1.0).abs() < 0.1), "{ratios:?}");
    // Poses known to 0.003 deg and 10 mm: their uncertainty dominates and is propagated.
    let mut c = Matrix6::zeros();
    for k in 0..3 {
        c[(k, k)] = 3e-3f64.to_radians().powi(2);
        c[(k + 3, k + 3)] = 10.0f64.powi(2);
    }
    let ratios = monte_carlo(Some(c), 2000, 6);
    println!("uncertain poses: predicted/empirical {ratios:.3?}");
    assert!(ratios.iter().all(|r| (r - 1.0).abs() < 0.1), "{ratios:?}");
}

#[test]
fn a_gross_error_is_flagged_and_left_out() {
    let camera = Photogrammetric::crane_paper();
    let poses = stations(TARGET);
    let mut rng = Rng::new(9);
    let mut sightings: Vec<_> = poses
        .iter()
        .map(|p| {
            let px = camera.project(&p.transform(&TARGET)).unwrap()
                + Vector2::new(rng.normal(), rng.normal()) * 0.5;
            pixel_sighting(*p, &camera, px, 0.5)
        })
        .collect();
    if let Observed::Pixel { pixel, .. } = &mut sightings[2].observed {
        *pixel += Vector2::new(8.0, -6.0);
    }
    let x = intersect(&sightings, &IntersectOptions::default()).unwrap();
    assert_eq!(x.outlier, vec![false, false, true, false]);
    assert_eq!(x.redundancy, 3);
    let clean = intersect(
        &[sightings[0], sightings[1], sightings[3]],
        &IntersectOptions::default(),
    )
    .unwrap();
    assert!((x.point - clean.point).norm() < 1e-6);
    // With two images the error is seen but cannot be attributed: both are flagged.
    let two = intersect(&sightings[1..3], &IntersectOptions::default()).unwrap();
    assert_eq!(two.outlier, vec![true, true]);
    assert_eq!(two.test_dof, vec![1, 1]);
}

#[test]
fn generalized_rays_intersect_like_pixels() {
    let camera = Pinhole::new(1000.0, 1000.0, 500.0, 400.0);
    let target = Vector3::new(0.3, -0.2, 5.0);
    let devices = [
        Pose::identity(),
        Pose::new(
            matrix_from_rvec(&Vector3::new(0.0, 0.3, 0.0)),
            Vector3::new(-1.5, 0.0, 0.2),
        ),
    ];
    // A device whose ray starts away from its origin.
    let origin = Vector3::new(0.2, 0.1, 0.0);
    let sightings: Vec<Sighting> = devices
        .iter()
        .map(|pose| Sighting {
            pose: *pose,
            pose_covariance: None,
            observed: Observed::Ray {
                origin,
                direction: pose.transform(&target) - origin,
                sigma_rad: 1e-4,
            },
        })
        .chain(std::iter::once(pixel_sighting(
            devices[0],
            &camera,
            camera.project(&devices[0].transform(&target)).unwrap(),
            0.5,
        )))
        .collect();
    let x = intersect(&sightings, &IntersectOptions::default()).unwrap();
    assert!((x.point - target).norm() < 1e-9, "{}", x.point);
    assert!(x.covariance.diagonal().iter().all(|v| *v > 0.0));
}

#[test]
fn bad_input_gives_typed_errors() {
    let camera = Pinhole::new(1000.0, 1000.0, 500.0, 400.0);
    let target = Vector3::new(0.0, 0.0, 5.0);
    let a = Pose::identity();
    let px = camera.project(&a.transform(&target)).unwrap();
    let one = [pixel_sighting(a, &camera, px, 0.5)];
    let err = intersect(&one, &IntersectOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    // The same camera twice: parallel rays.
    let same = [one[0], one[0]];
    let err = intersect(&same, &IntersectOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Degenerate, "{err}");
    let bad_sigma = [
        one[0],
        pixel_sighting(
            Pose::new(Matrix3::identity(), Vector3::x()),
            &camera,
            px,
            0.0,
        ),
    ];
    let err = intersect(&bad_sigma, &IntersectOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
}
