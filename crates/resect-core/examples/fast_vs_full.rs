//! How often `auto`'s fast path and its full search disagree (pose, ambiguity), and what each costs, over the
//! crane protocol's small scenes, coplanar and not: `cargo run --release --example fast_vs_full -- SCENES [4,5,6]
//! [3d|plane]`.

use resect_core::camera::CameraModel;
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::pose::rotation_angle;
use resect_core::sim::wang_zhao_scene;
use std::time::Instant;

fn main() {
    let scenes: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2000);
    let full = SolveOptions {
        fast_path: false,
        ..SolveOptions::default()
    };
    let sizes: Vec<usize> = std::env::args()
        .nth(2)
        .map(|a| a.split(',').filter_map(|v| v.parse().ok()).collect())
        .unwrap_or_else(|| vec![4, 5, 6, 8, 12]);
    // `3d` leaves the coplanar scenes out, `plane` the others
    let planes: &[bool] = match std::env::args().nth(3).as_deref() {
        Some("3d") => &[false],
        Some("plane") => &[true],
        _ => &[false, true],
    };
    for (n, coplanar) in sizes
        .into_iter()
        .flat_map(|n| planes.iter().map(move |&c| (n, c)))
    {
        for sigma in [0.5, 1.0, 2.0, 3.0] {
            let (mut pose_differs, mut verdict_differs, mut fast_taken) = (0, 0, 0);
            let (mut other_minimum, mut full_only_ambiguous) = (0, 0);
            let mut max_rot: f64 = 0.0;
            let (mut t_auto, mut t_full) = (0.0, 0.0);
            for k in 0..scenes {
                let s =
                    wang_zhao_scene(n, sigma, coplanar, None, 1_000_000 * n as u64 + k).unwrap();
                let bearings = s.bearings();
                let obs = Some((&s.camera as &dyn CameraModel, s.pixels.as_slice()));
                let options = SolveOptions {
                    noise_sigma: Some(sigma),
                    ..SolveOptions::default()
                };
                let t = Instant::now();
                let a = solve_pnp(&s.object_points, &bearings, Method::Auto, &options, obs);
                t_auto += t.elapsed().as_secs_f64();
                let t = Instant::now();
                let f = solve_pnp(
                    &s.object_points,
                    &bearings,
                    Method::Auto,
                    &SolveOptions {
                        noise_sigma: Some(sigma),
                        ..full
                    },
                    obs,
                );
                t_full += t.elapsed().as_secs_f64();
                let (Ok(a), Ok(f)) = (a, f) else { continue };
                if a.stats
                    .iter()
                    .any(|(k, v)| *k == "path" && format!("{v:?}").contains("fast"))
                {
                    fast_taken += 1;
                }
                let rot = rotation_angle(&a.pose.rotation, &f.pose.rotation);
                let dt =
                    (a.pose.translation - f.pose.translation).norm() / f.pose.translation.norm();
                max_rot = max_rot.max(rot);
                if rot > 1e-9 || dt > 1e-9 {
                    pose_differs += 1;
                }
                if rot > 1e-5 || dt > 1e-5 {
                    other_minimum += 1;
                }
                if a.ambiguous != f.ambiguous {
                    if std::env::var("SHOW").is_ok() {
                        let all = resect_core::estimate::solve_pnp_all(
                            &s.object_points,
                            &bearings,
                            Method::Auto,
                            &SolveOptions {
                                noise_sigma: Some(sigma),
                                ..full
                            },
                            obs,
                        )
                        .unwrap();
                        let minima: Vec<String> = all
                            .iter()
                            .map(|m| {
                                format!(
                                    "{:.3}@{:.2}deg",
                                    2.0 * m.cost / sigma / sigma,
                                    rotation_angle(&m.pose.rotation, &f.pose.rotation).to_degrees()
                                )
                            })
                            .collect();
                        println!(
                            "  scene {k}: fast {:.3} ({:?}), full minima chi2 {minima:?}, fast starts {}",
                            2.0 * a.cost / sigma / sigma,
                            a.candidates.len(),
                            a.stats.iter().find(|(k, _)| *k == "starts").map(|s| format!("{:?}", s.1)).unwrap_or_default()
                        );
                    }
                    verdict_differs += 1;
                    full_only_ambiguous += usize::from(f.ambiguous);
                }
            }
            println!(
                "n {n:2} {} sigma {sigma:.1}: fast taken {fast_taken:5}, pose differs {pose_differs:4} \
                 (another minimum {other_minimum:4}), ambiguous differs {verdict_differs:4} (full only \
                 {full_only_ambiguous:4}), auto {:.1} us, full {:.1} us, max rot diff {max_rot:.1e}",
                if coplanar { "coplanar" } else { "3d      " },
                1e6 * t_auto / scenes as f64,
                1e6 * t_full / scenes as f64
            );
        }
    }
}
