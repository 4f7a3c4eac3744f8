//! The pose from points and lines: exact on noise-free data for every composition of features (pinhole and
//! distorted cameras), more accurate with the edges of a steel frame than with its few points alone, the fit test
//! at its rate, a wrong line caught, the precision covering the errors, RANSAC through outliers among points and
//! lines, and a typed error for each bad argument.

use nalgebra::{Matrix3, Vector2, Vector3};
use resect_core::camera::{CameraModel, OpenCv, Pinhole};
use resect_core::error::{Configuration, Error};
use resect_core::estimate::{
    ransac_pnpl, solve_pnp, solve_pnpl, Method, PnplPixels, Solution, SolveOptions,
};
use resect_core::pose::{rotation_angle, rvec_from_matrix, Pose};
use resect_core::refine::Loss;
use resect_core::rng::Rng;
use resect_core::robust::RansacOptions;

type V3 = Vector3<f64>;
type V2 = Vector2<f64>;

/// The corners of a box of 4 x 3 x 2 (m) about the origin.
fn corners() -> Vec<V3> {
    let mut c = Vec::new();
    for x in [-2.0, 2.0] {
        for y in [-1.5, 1.5] {
            for z in [-1.0, 1.0] {
                c.push(V3::new(x, y, z));
            }
        }
    }
    c
}

/// The edges of the box (12) and two diagonal braces: a steel frame.
fn frame_edges() -> Vec<[V3; 2]> {
    let c = corners();
    let mut edges = Vec::new();
    for i in 0..8 {
        for j in i + 1..8 {
            let d = c[j] - c[i];
            let axis = d.iter().filter(|v| v.abs() > 0.0).count() == 1;
            if axis {
                edges.push([c[i], c[j]]);
            }
        }
    }
    edges.push([c[0], c[7]]);
    edges.push([c[1], c[6]]);
    edges
}

/// A camera 9 to 13 m from the frame's centre looking at it from a random direction, with a random roll.
fn pose_looking_at_frame(rng: &mut Rng) -> Pose {
    let mut dir = rng.unit_vector();
    dir.z = dir.z.abs() * 0.5 + 0.2;
    let centre = dir.normalize() * rng.uniform_in(9.0, 13.0);
    let z = (-centre).normalize();
    let x = z.cross(&V3::z()).normalize();
    let y = z.cross(&x);
    let look = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    let roll = resect_core::pose::matrix_from_rvec(&(V3::z() * rng.uniform_in(-0.5, 0.5)));
    let rotation = roll * look;
    Pose::new(rotation, -rotation * centre)
}

/// A problem of points and lines with its truth.
struct Scene {
    pose: Pose,
    points: Vec<V3>,
    pixels: Vec<V2>,
    bearings: Vec<V3>,
    lines: Vec<[V3; 2]>,
    line_pixels: Vec<[V2; 2]>,
    line_bearings: Vec<[V3; 2]>,
}

impl Scene {
    /// `n_points` random points inside the frame and the given lines, imaged by `camera` with Gaussian pixel
    /// noise `sigma`.
    fn new(
        rng: &mut Rng,
        camera: &dyn CameraModel,
        n_points: usize,
        lines: Vec<[V3; 2]>,
        sigma: f64,
    ) -> Scene {
        let pose = pose_looking_at_frame(rng);
        let points: Vec<V3> = (0..n_points)
            .map(|_| {
                V3::new(
                    rng.uniform_in(-2.0, 2.0),
                    rng.uniform_in(-1.5, 1.5),
                    rng.uniform_in(-1.0, 1.0),
                )
            })
            .collect();
        let mut image = |x: &V3| {
            camera.project(&pose.transform(x)).unwrap()
                + V2::new(rng.normal(), rng.normal()) * sigma
        };
        let pixels: Vec<V2> = points.iter().map(&mut image).collect();
        let line_pixels: Vec<[V2; 2]> =
            lines.iter().map(|l| [image(&l[0]), image(&l[1])]).collect();
        let unproject = |p: &V2| camera.unproject(p).unwrap();
        Scene {
            pose,
            bearings: pixels.iter().map(unproject).collect(),
            line_bearings: line_pixels
                .iter()
                .map(|l| l.map(|p| unproject(&p)))
                .collect(),
            points,
            pixels,
            lines,
            line_pixels,
        }
    }

    fn solve(&self, camera: &dyn CameraModel, options: &SolveOptions) -> Vec<Solution> {
        let pixels = PnplPixels {
            camera,
            points: &self.pixels,
            lines: &self.line_pixels,
        };
        solve_pnpl(
            &self.points,
            &self.bearings,
            &self.lines,
            &self.line_bearings,
            Some(pixels),
            options,
        )
        .unwrap()
    }
}

fn pinhole() -> Pinhole {
    Pinhole::new(800.0, 800.0, 320.0, 240.0)
}

fn distorted() -> OpenCv {
    OpenCv::new(
        800.0,
        790.0,
        330.0,
        235.0,
        [-0.25, 0.08, 0.001, -0.0005, 0.0, 0.0, 0.0, 0.0],
    )
}

/// Random lines of the frame's volume (two random points each), for the minimal compositions.
fn random_lines(rng: &mut Rng, n: usize) -> Vec<[V3; 2]> {
    let mut point = || {
        V3::new(
            rng.uniform_in(-2.0, 2.0),
            rng.uniform_in(-1.5, 1.5),
            rng.uniform_in(-1.0, 1.0),
        )
    };
    (0..n).map(|_| [point(), point()]).collect()
}

#[test]
fn noise_free_data_give_the_exact_pose_for_every_composition() {
    let mut rng = Rng::new(1);
    let pin = pinhole();
    let dist = distorted();
    let options = SolveOptions::default();
    // (points, lines, camera): the four minimal compositions, many of both, and a distorted camera
    let cases: [(usize, usize, &dyn CameraModel); 7] = [
        (0, 3, &pin),
        (1, 2, &pin),
        (2, 1, &pin),
        (3, 0, &pin),
        (20, 14, &pin),
        (0, 14, &dist),
        (6, 8, &dist),
    ];
    for (np, nl, camera) in cases {
        for trial in 0..10 {
            let lines = match nl {
                14 => frame_edges(),
                _ => random_lines(&mut rng, nl),
            };
            let s = Scene::new(&mut rng, camera, np, lines, 0.0);
            let all = s.solve(camera, &options);
            let found = all.iter().position(|sol| sol.pose.same_as(&s.pose, 1e-9));
            assert!(
                found.is_some(),
                "{np} points, {nl} lines, trial {trial}: {:?}",
                all[0].pose
            );
            if np + nl > 3 {
                assert_eq!(
                    found,
                    Some(0),
                    "{np} points, {nl} lines: the truth is not the best"
                );
                assert!(all[0].fit_ok && all[0].converged && !all[0].ambiguous);
                assert!(all[0].rms < 1e-6);
            } else {
                assert!(
                    all[0].ambiguous,
                    "a minimal problem has several exact poses"
                );
            }
            assert_eq!(all[0].residuals.len(), np + nl);
        }
    }
}

#[test]
fn bearings_without_a_camera_give_the_exact_pose_and_residuals_in_radians() {
    let mut rng = Rng::new(6);
    let camera = pinhole();
    for (np, nl) in [(0, 14), (5, 6), (2, 1)] {
        let lines = match nl {
            14 => frame_edges(),
            _ => random_lines(&mut rng, nl),
        };
        let s = Scene::new(&mut rng, &camera, np, lines, 0.0);
        let all = solve_pnpl(
            &s.points,
            &s.bearings,
            &s.lines,
            &s.line_bearings,
            None,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(
            all.iter().any(|sol| sol.pose.same_as(&s.pose, 1e-9)),
            "{np} {nl}"
        );
        // 0.5 px of noise is about 6e-4 rad at this focal length: within the default 1e-3 rad
        let noisy = Scene::new(&mut rng, &camera, np, s.lines.clone(), 0.5);
        let best = &solve_pnpl(
            &noisy.points,
            &noisy.bearings,
            &noisy.lines,
            &noisy.line_bearings,
            None,
            &SolveOptions::default(),
        )
        .unwrap()[0];
        // (three features fit exactly)
        assert!(
            best.rms < 2e-3 && (np + nl == 3 || best.rms > 1e-5),
            "{}",
            best.rms
        );
    }
}

/// The rotation errors (degrees) of `scenes` steel frames with 4 points, solved with the frame's lines and with
/// the points alone, and the best solutions with the lines.
fn frame_errors(scenes: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<(Scene, Solution)>) {
    let mut rng = Rng::new(seed);
    let camera = pinhole();
    let options = SolveOptions {
        noise_sigma: Some(1.0),
        ..SolveOptions::default()
    };
    let (mut with_lines, mut points_only, mut solved) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..scenes {
        let s = Scene::new(&mut rng, &camera, 4, frame_edges(), 1.0);
        let best = s.solve(&camera, &options).swap_remove(0);
        with_lines.push(rotation_angle(&best.pose.rotation, &s.pose.rotation).to_degrees());
        let obs = Some((&camera as &dyn CameraModel, s.pixels.as_slice()));
        let alone = solve_pnp(&s.points, &s.bearings, Method::Auto, &options, obs).unwrap();
        points_only.push(rotation_angle(&alone.pose.rotation, &s.pose.rotation).to_degrees());
        solved.push((s, best));
    }
    (with_lines, points_only, solved)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn the_edges_of_a_steel_frame_beat_its_four_points_and_their_verdicts_hold() {
    let (with_lines, points_only, solved) = frame_errors(200, 2);
    let (ml, mp) = (median(with_lines), median(points_only));
    eprintln!("median rotation error: lines + 4 points {ml:.4} deg, 4 points {mp:.4} deg");
    assert!(ml < 0.5 * mp, "{ml} vs {mp}");
    // the fit test at 0.1 %: about one scene in a thousand fails it
    let fit_ok = solved.iter().filter(|(_, b)| b.fit_ok).count();
    eprintln!("fit_ok {fit_ok} / {}", solved.len());
    assert!(fit_ok >= 196, "{fit_ok}");
    // the precision at the given sigma covers the errors: every rotation and centre component within 3 sigma
    let covered = solved
        .iter()
        .filter(|(s, b)| {
            let p = b.precision.as_ref().expect("a precision");
            let w = rvec_from_matrix(&(b.pose.rotation * s.pose.rotation.transpose()));
            let cov = p.covariance(&b.pose);
            let dc = b.pose.center() - s.pose.center();
            (0..3).all(|k| {
                w[k].abs() <= 3.0 * cov[(k, k)].sqrt()
                    && dc[k].abs() <= 3.0 * cov[(k + 3, k + 3)].sqrt()
            })
        })
        .count();
    eprintln!("within 3 sigma: {covered} / {}", solved.len());
    assert!(covered >= 190, "{covered}");
    assert!(solved.iter().all(|(_, b)| !b.ambiguous));
}

#[test]
fn a_wrong_line_fails_the_fit_test_and_a_robust_loss_bounds_it() {
    let mut rng = Rng::new(3);
    let camera = pinhole();
    let options = SolveOptions::default();
    let (mut squared, mut bounded) = (Vec::new(), Vec::new());
    for _ in 0..10 {
        let mut s = Scene::new(&mut rng, &camera, 4, frame_edges(), 0.5);
        assert!(s.solve(&camera, &options)[0].fit_ok);
        // one edge matched to the wrong image segment: its ends moved 25 px across
        let [a, b] = s.line_pixels[5];
        let across = V2::new(-(b - a).y, (b - a).x).normalize() * 25.0;
        s.line_pixels[5] = [a + across, b + across];
        s.line_bearings[5] = s.line_pixels[5].map(|p| camera.unproject(&p).unwrap());
        let best = &s.solve(&camera, &options)[0];
        assert!(!best.fit_ok, "{:?}", best.residuals);
        assert!(
            best.warnings.iter().any(|w| w.contains("sigma")),
            "{:?}",
            best.warnings
        );
        // a robust loss on every feature bounds what the wrong line pulls
        let cauchy = SolveOptions {
            loss: Loss::Cauchy(2.0),
            ..SolveOptions::default()
        };
        let robust = &s.solve(&camera, &cauchy)[0];
        let error = |p: &Pose| rotation_angle(&p.rotation, &s.pose.rotation);
        squared.push(error(&best.pose));
        bounded.push(error(&robust.pose));
    }
    let (sq, cy) = (median(squared), median(bounded));
    eprintln!(
        "a wrong line: median rotation error least squares {sq:.2e} rad, Cauchy {cy:.2e} rad"
    );
    assert!(cy < 0.5 * sq, "{cy} vs {sq}");
}

#[test]
fn ransac_finds_the_inliers_among_half_outliers() {
    let mut rng = Rng::new(4);
    let camera = pinhole();
    for trial in 0..5 {
        let mut s = Scene::new(&mut rng, &camera, 20, frame_edges(), 0.5);
        // half of the points and half of the lines are matched to random image features
        let random_pixel =
            |rng: &mut Rng| V2::new(rng.uniform_in(0.0, 640.0), rng.uniform_in(0.0, 480.0));
        let outlier_points: Vec<bool> = (0..20).map(|i| i % 2 == 0).collect();
        let outlier_lines: Vec<bool> = (0..s.lines.len()).map(|j| j % 2 == 1).collect();
        for i in 0..20 {
            if outlier_points[i] {
                s.pixels[i] = random_pixel(&mut rng);
                s.bearings[i] = camera.unproject(&s.pixels[i]).unwrap();
            }
        }
        for j in 0..s.lines.len() {
            if outlier_lines[j] {
                s.line_pixels[j] = [random_pixel(&mut rng), random_pixel(&mut rng)];
                s.line_bearings[j] = s.line_pixels[j].map(|p| camera.unproject(&p).unwrap());
            }
        }
        let pixels = PnplPixels {
            camera: &camera,
            points: &s.pixels,
            lines: &s.line_pixels,
        };
        let options = RansacOptions {
            threshold: 3.0,
            seed: trial,
            ..RansacOptions::default()
        };
        let found = ransac_pnpl(
            &s.points,
            &s.bearings,
            &s.lines,
            &s.line_bearings,
            Some(pixels),
            &options,
        )
        .unwrap();
        let error = rotation_angle(&found.pose.rotation, &s.pose.rotation).to_degrees();
        assert!(error < 0.2, "trial {trial}: {error} deg");
        let wrong_points = (0..20)
            .filter(|&i| found.point_inliers[i] == outlier_points[i])
            .count();
        let wrong_lines = (0..s.lines.len())
            .filter(|&j| found.line_inliers[j] == outlier_lines[j])
            .count();
        assert!(
            wrong_points <= 1 && wrong_lines <= 1,
            "{wrong_points} {wrong_lines}"
        );
        assert!(
            found.fit_ok && found.converged && !found.ambiguous,
            "{:?}",
            found.warnings
        );
        assert!(found.precision.is_some());
    }
}

#[test]
fn bad_arguments_give_typed_errors_naming_them() {
    let mut rng = Rng::new(5);
    let camera = pinhole();
    let s = Scene::new(&mut rng, &camera, 4, frame_edges(), 0.0);
    let options = SolveOptions::default();
    let run = |points: &[V3], bearings: &[V3], lines: &[[V3; 2]], line_bearings: &[[V3; 2]]| {
        solve_pnpl(points, bearings, lines, line_bearings, None, &options).unwrap_err()
    };
    let (x, b, l, lb) = (&s.points, &s.bearings, &s.lines, &s.line_bearings);
    let argument = |e: Error| e.argument();
    assert_eq!(argument(run(x, &b[..3], l, lb)), Some("bearings"));
    assert_eq!(argument(run(x, b, l, &lb[..3])), Some("line_bearings"));
    let mut bad = x.clone();
    bad[2].y = f64::NAN;
    assert_eq!(argument(run(&bad, b, l, lb)), Some("object_points"));
    let mut bad = l.clone();
    bad[1][0].z = f64::INFINITY;
    assert_eq!(argument(run(x, b, &bad, lb)), Some("line_points"));
    let mut bad = l.clone();
    bad[3][1] = bad[3][0];
    let e = run(x, b, &bad, lb);
    assert!(
        matches!(
            e,
            Error::ZeroLengthLine {
                argument: "line_points",
                index: 3
            }
        ),
        "{e}"
    );
    let mut bad = lb.clone();
    bad[4][1] = bad[4][0] * 2.0;
    let e = run(x, b, l, &bad);
    assert!(
        matches!(
            e,
            Error::ZeroLengthLine {
                argument: "line_bearings",
                index: 4
            }
        ),
        "{e}"
    );
    let mut bad = lb.clone();
    bad[0][0] = V3::zeros();
    assert_eq!(argument(run(x, b, l, &bad)), Some("line_bearings"));
    bad[0][0] = V3::new(f64::NAN, 0.0, 1.0);
    assert_eq!(argument(run(x, b, l, &bad)), Some("line_bearings"));
    let mut bad = b.clone();
    bad[1] = V3::new(0.0, f64::NAN, 1.0);
    assert_eq!(argument(run(&x[..], &bad, l, lb)), Some("bearings"));
    let e = run(&x[..1], &b[..1], &l[..1], &lb[..1]);
    assert!(
        matches!(
            e,
            Error::TooFewFeatures {
                points: 1,
                lines: 1,
                ..
            }
        ),
        "{e}"
    );
    // pixels: lengths, finiteness, a zero-length segment
    let with_pixels = |points: &[V2], lines: &[[V2; 2]]| {
        let pixels = PnplPixels {
            camera: &camera,
            points,
            lines,
        };
        solve_pnpl(x, b, l, lb, Some(pixels), &options).unwrap_err()
    };
    assert_eq!(
        argument(with_pixels(&s.pixels[..2], &s.line_pixels)),
        Some("pixels")
    );
    assert_eq!(
        argument(with_pixels(&s.pixels, &s.line_pixels[..2])),
        Some("line_pixels")
    );
    let mut bad = s.line_pixels.clone();
    bad[2][0].x = f64::NAN;
    assert_eq!(argument(with_pixels(&s.pixels, &bad)), Some("line_pixels"));
    // configurations that determine no pose
    let parallel: Vec<[V3; 2]> = (0..4)
        .map(|k| {
            [
                V3::new(k as f64, (k * k) as f64, 0.0),
                V3::new(k as f64, (k * k) as f64, 1.0),
            ]
        })
        .collect();
    let parallel_bearings: Vec<[V3; 2]> = parallel
        .iter()
        .map(|l| l.map(|p| s.pose.transform(&p)))
        .collect();
    let e = run(&[], &[], &parallel, &parallel_bearings);
    assert_eq!(
        e,
        Error::DegenerateConfiguration {
            configuration: Configuration::ParallelLines
        }
    );
    let concurrent: Vec<[V3; 2]> = [V3::x(), V3::y(), V3::z(), V3::new(1.0, 1.0, 1.0)]
        .iter()
        .map(|d| [V3::new(0.5, 0.5, 0.5), V3::new(0.5, 0.5, 0.5) + d])
        .collect();
    let concurrent_bearings: Vec<[V3; 2]> = concurrent
        .iter()
        .map(|l| l.map(|p| s.pose.transform(&p)))
        .collect();
    let e = run(&[], &[], &concurrent, &concurrent_bearings);
    assert_eq!(
        e,
        Error::DegenerateConfiguration {
            configuration: Configuration::ConcurrentLines
        }
    );
    let on_one_line = [V3::zeros(), V3::x(), V3::x() * 2.0];
    let seen: Vec<V3> = on_one_line.iter().map(|p| s.pose.transform(p)).collect();
    let e = run(
        &on_one_line,
        &seen,
        &[[V3::x() * 3.0, V3::x() * 4.0]],
        &[[
            s.pose.transform(&(V3::x() * 3.0)),
            s.pose.transform(&(V3::x() * 4.0)),
        ]],
    );
    assert_eq!(
        e,
        Error::DegenerateConfiguration {
            configuration: Configuration::CollinearPoints
        }
    );
    // RANSAC: too few features for a consensus, and its options
    let e = ransac_pnpl(
        &x[..2],
        &b[..2],
        &l[..1],
        &lb[..1],
        None,
        &RansacOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            Error::TooFewFeatures {
                required: 4,
                points: 2,
                lines: 1,
                ..
            }
        ),
        "{e}"
    );
    let bad_threshold = RansacOptions {
        threshold: -1.0,
        ..RansacOptions::default()
    };
    let e = ransac_pnpl(x, b, l, lb, None, &bad_threshold).unwrap_err();
    assert_eq!(e.argument(), Some("threshold"));
}
