//! Orthogonal iteration, RPP and POSIT through the public entry point: exactness on noise-free scenes of the
//! crane paper's simulator (random attitudes and the attitude sweep of its Fig. 10), with the wrong local minima
//! of the iterative methods counted rather than hidden; both planar minima from RPP and both POSIT branches; the
//! bad-pose rates under noise; degenerate input.

use nalgebra::Vector3;
use resect_core::estimate::{solve_pnp, solve_pnp_all, Method};
use resect_core::metrics::attitude_error_deg;
use resect_core::pnp::{oi, posit, rpp};
use resect_core::pose::{rotation_angle, Pose};
use resect_core::sim;
use resect_core::ErrorKind;

mod common;
use common::{collinear_points, rotation_and_centre_error, unrefined};

fn exact(truth: &Pose, pose: &Pose) -> bool {
    let (r, c) = rotation_and_centre_error(truth, pose);
    r < 1e-8 && c < 1e-8
}

/// Outcome counts over noise-free scenes: the best pose exact, the truth among the poses but not first, the
/// truth missed (a wrong local minimum or a diverged iteration, the rotation error > 1e-3 rad), and inexact
/// (the right basin but not within 1e-8: a convergence failure, never expected); `no_pose` counts the misses
/// where the method returned nothing.
#[derive(Debug, Default)]
struct Tally {
    scenes: usize,
    best_exact: usize,
    truth_listed: usize,
    wrong_minimum: usize,
    inexact: usize,
    no_pose: usize,
    worst_exact_rotation: f64,
}

fn tally_scene(tally: &mut Tally, method: Method, scene: &sim::CentralScene) {
    tally.scenes += 1;
    let truth = scene.pose_true;
    let all = match solve_pnp_all(
        &scene.object_points,
        &scene.bearings(),
        method,
        &unrefined(),
        None,
    ) {
        Ok(all) => all,
        Err(e) => {
            // An iterative method may break down (POSIT at close range): no pose, counted as a miss.
            assert_eq!(e.kind(), ErrorKind::NoSolution, "{method}: {e}");
            tally.no_pose += 1;
            tally.wrong_minimum += 1;
            return;
        }
    };
    for s in &all {
        assert!(s.pose.rotation.iter().all(|v| v.is_finite()));
        assert!(s.pose.translation.iter().all(|v| v.is_finite()));
    }
    let best = &all[0].pose;
    if exact(&truth, best) {
        tally.best_exact += 1;
        tally.worst_exact_rotation = tally
            .worst_exact_rotation
            .max(rotation_and_centre_error(&truth, best).0);
    } else if all.iter().any(|s| exact(&truth, &s.pose)) {
        tally.truth_listed += 1;
    } else if all
        .iter()
        .any(|s| rotation_and_centre_error(&truth, &s.pose).0 < 1e-3)
    {
        tally.inexact += 1;
    } else {
        tally.wrong_minimum += 1;
    }
}

/// 200 random scenes, n = 4..15.
fn random_scenes(method: Method, coplanar: bool) -> Tally {
    let mut tally = Tally::default();
    for k in 0..200u64 {
        let n = 4 + (k as usize % 12);
        let scene = sim::wang_zhao_scene(n, 0.0, coplanar, None, 7000 + k).unwrap();
        tally_scene(&mut tally, method, &scene);
    }
    println!("{method} coplanar={coplanar} random attitudes: {tally:?}");
    tally
}

/// The attitude sweep of the crane paper's Fig. 10: 0..80 deg by 10, 20 scenes each, n = 4..15.
fn attitude_sweep(method: Method, coplanar: bool) -> Vec<(f64, Tally)> {
    (0..=8)
        .map(|step| {
            let attitude = 10.0 * step as f64;
            let mut tally = Tally::default();
            for k in 0..20u64 {
                let n = 4 + (k as usize % 12);
                let seed = 9000 + 100 * step as u64 + k;
                let scene = sim::wang_zhao_scene(n, 0.0, coplanar, Some(attitude), seed).unwrap();
                tally_scene(&mut tally, method, &scene);
            }
            println!("{method} coplanar={coplanar} attitude {attitude} deg: {tally:?}");
            (attitude, tally)
        })
        .collect()
}

#[test]
fn oi_is_exact_on_noise_free_scenes_up_to_a_few_wrong_minima() {
    for coplanar in [false, true] {
        let t = random_scenes(Method::Oi, coplanar);
        assert_eq!(t.inexact, 0, "{t:?}");
        assert!(t.worst_exact_rotation < 1e-8);
        // The weak-perspective start can lead to the wrong planar minimum (and rarely a wrong 3D one).
        let limit = if coplanar { 40 } else { 10 };
        assert!(t.wrong_minimum <= limit, "coplanar={coplanar}: {t:?}");
        assert_eq!(t.best_exact + t.wrong_minimum, t.scenes, "{t:?}");
        let sweep = attitude_sweep(Method::Oi, coplanar);
        let wrong: usize = sweep.iter().map(|(_, t)| t.wrong_minimum).sum();
        // OI converges linearly; along the flat valley of a steeply tilted plane it can still be short of 1e-8
        // rad at the iteration cap (one scene at 60 deg: 3e-8 after 5000 iterations).
        let inexact: usize = sweep.iter().map(|(_, t)| t.inexact).sum();
        println!("oi coplanar={coplanar} sweep: {wrong} wrong minima, {inexact} short of 1e-8 at the cap");
        assert!(inexact <= 1, "{inexact}");
        assert!(wrong <= if coplanar { 20 } else { 5 }, "{wrong}");
    }
}

#[test]
fn rpp_is_exact_on_noise_free_coplanar_scenes() {
    let t = random_scenes(Method::Rpp, true);
    assert_eq!(t.inexact, 0, "{t:?}");
    assert!(t.wrong_minimum <= 2, "{t:?}");
    assert!(t.best_exact + t.truth_listed + t.wrong_minimum == t.scenes);
    assert!(t.best_exact >= 198, "{t:?}");
    let sweep = attitude_sweep(Method::Rpp, true);
    for (attitude, t) in &sweep {
        assert_eq!(t.wrong_minimum, 0, "{attitude}: {t:?}");
        assert!(t.best_exact >= 19, "{attitude}: {t:?}");
    }
    // The slow OI tail (see the OI test): at most one scene short of 1e-8 at the cap.
    assert!(sweep.iter().map(|(_, t)| t.inexact).sum::<usize>() <= 1);
}

#[test]
fn rpp_returns_both_planar_minima_at_large_tilt() {
    // At large tilt the object-space error has two local minima; RPP must return the truth whichever one its
    // first orthogonal iteration lands in, and report the other as a second pose.
    let (mut scenes, mut two, mut oi_wrong) = (0, 0, 0);
    for attitude in [50.0, 60.0, 70.0, 80.0] {
        for k in 0..25u64 {
            let n = 4 + (k as usize % 8);
            let scene = sim::wang_zhao_scene(n, 0.0, true, Some(attitude), 500 + k).unwrap();
            let bearings = scene.bearings();
            let truth = scene.pose_true;
            let poses = rpp::rpp(&scene.object_points, &bearings);
            scenes += 1;
            assert!(
                poses.iter().any(|p| exact(&truth, p)),
                "attitude {attitude} seed {k}: truth not among {} poses",
                poses.len()
            );
            assert!(
                exact(&truth, &poses[0]),
                "the exact pose has the lower error"
            );
            if poses.len() >= 2 {
                two += 1;
                // The second pose is a genuine, distinct minimum: OI started there stays there.
                let second = &poses[1];
                assert!(rotation_and_centre_error(&truth, second).0 > 1e-3);
                let (again, _, _) =
                    oi::oi_from(&scene.object_points, &bearings, &second.rotation).unwrap();
                assert!(rotation_angle(&again.rotation, &second.rotation) < 1e-6);
            }
            let first = oi::oi(&scene.object_points, &bearings);
            if !exact(&truth, &first[0]) {
                oi_wrong += 1;
            }
        }
    }
    println!(
        "RPP large tilt: {two} of {scenes} scenes with two minima; OI alone wrong in {oi_wrong}"
    );
    assert!(
        two * 10 >= scenes * 8,
        "two minima in only {two} of {scenes}"
    );
}

#[test]
fn posit_is_exact_on_noise_free_scenes_with_both_branches() {
    for coplanar in [false, true] {
        let t = random_scenes(Method::Posit, coplanar);
        assert_eq!(t.inexact, 0, "coplanar={coplanar}: {t:?}");
        assert!(t.wrong_minimum <= 10, "coplanar={coplanar}: {t:?}");
        let sweep = attitude_sweep(Method::Posit, coplanar);
        assert!(sweep.iter().all(|(_, t)| t.inexact == 0));
        // Coplanar POSIT cannot hold a nearly frontal plane at close range: the tilt follows from the square
        // root of the perspective corrections (`(lambda + i mu)^2 = C`), so near zero tilt a small error in the
        // corrections gives a much larger tilt and the iteration leaves the true pose (every scene at 0 deg,
        // about half at 10 deg, in this simulator). Counted over 30..80 deg, reported below 30.
        let low: usize = sweep
            .iter()
            .filter(|(a, _)| *a < 30.0)
            .map(|(_, t)| t.wrong_minimum)
            .sum();
        let high: usize = sweep
            .iter()
            .filter(|(a, _)| *a >= 30.0)
            .map(|(_, t)| t.wrong_minimum)
            .sum();
        println!("posit coplanar={coplanar} sweep: {low} wrong of 60 below 30 deg, {high} of 120 at 30..80 deg");
        assert!(high <= 5, "coplanar={coplanar}: {high} wrong at 30..80 deg");
        if !coplanar {
            assert!(low <= 3, "{low}");
        }
    }
}

#[test]
fn coplanar_posit_returns_both_branches() {
    let (mut scenes, mut two, mut found, mut not_first) = (0, 0, 0, 0);
    for k in 0..50u64 {
        let scene = sim::wang_zhao_scene(6, 0.0, true, Some(60.0), 300 + k).unwrap();
        let bearings = scene.bearings();
        let results = posit::posit_coplanar(
            &scene.object_points,
            &bearings,
            &posit::PositOptions::default(),
        );
        scenes += 1;
        assert!(results.len() <= 2);
        if results.iter().any(|r| exact(&scene.pose_true, &r.pose)) {
            found += 1;
            if !exact(&scene.pose_true, &results[0].pose) {
                not_first += 1;
            }
        }
        if results.len() == 2 {
            two += 1;
            assert!(results[0].image_error <= results[1].image_error);
        }
    }
    println!(
        "coplanar POSIT at 60 deg: both branches kept in {two} of {scenes} scenes; truth found in {found} \
         ({not_first} not first)"
    );
    assert!(two * 2 >= scenes, "{two}");
    assert!(found * 10 >= scenes * 9, "{found}");
    assert_eq!(not_first, 0);
}

#[test]
fn bad_pose_rates_under_noise_for_the_record() {
    // sigma 3 px, n = 4, 300 scenes, random attitudes, no refinement.
    for (method, coplanar) in [
        (Method::Oi, false),
        (Method::Oi, true),
        (Method::Rpp, true),
        (Method::Posit, false),
        (Method::Posit, true),
    ] {
        let (mut bad, mut failed) = (0, 0);
        for k in 0..300u64 {
            let scene = sim::wang_zhao_scene(4, 3.0, coplanar, None, 20_000 + k).unwrap();
            match solve_pnp(
                &scene.object_points,
                &scene.bearings(),
                method,
                &unrefined(),
                None,
            ) {
                Ok(s) => {
                    assert!(s.pose.rotation.iter().all(|v| v.is_finite()));
                    if attitude_error_deg(&scene.pose_true.rotation, &s.pose.rotation) >= 10.0 {
                        bad += 1;
                    }
                }
                Err(e) => {
                    assert_eq!(e.kind(), ErrorKind::NoSolution, "{e}");
                    failed += 1;
                }
            }
        }
        let rate = (bad + failed) as f64 / 300.0;
        println!(
            "{method} coplanar={coplanar} sigma 3 px n 4: bad-pose rate {:.1} % ({bad} bad, {failed} none)",
            100.0 * rate
        );
        assert!(rate < 0.5, "{method} coplanar={coplanar}: {rate}");
    }
}

#[test]
fn degenerate_input_is_an_error_or_valid_poses() {
    let line: Vec<Vector3<f64>> = collinear_points();
    let bearings: Vec<Vector3<f64>> = line
        .iter()
        .map(|p| (p + Vector3::new(0.0, 0.0, 10.0)).normalize())
        .collect();
    for method in [Method::Oi, Method::Rpp, Method::Posit] {
        let err = solve_pnp(&line, &bearings, method, &unrefined(), None).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Degenerate, "{method}: {err}");
        assert!(err.to_string().contains("collinear"), "{err}");
        // The solvers themselves return nothing rather than fail.
        assert!(method.solve(&line, &bearings).is_empty(), "{method}");
    }
    // RPP is for planar targets only.
    let scene = sim::wang_zhao_scene(8, 0.0, false, None, 1).unwrap();
    let err = solve_pnp(
        &scene.object_points,
        &scene.bearings(),
        Method::Rpp,
        &unrefined(),
        None,
    )
    .unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Degenerate);
    assert!(err.to_string().contains("rpp works on coplanar"), "{err}");
    // Points behind the camera (every bearing reversed): an error or finite poses, never a panic or NaN.
    for coplanar in [false, true] {
        let scene = sim::wang_zhao_scene(8, 0.0, coplanar, None, 2).unwrap();
        let reversed: Vec<Vector3<f64>> = scene.bearings().iter().map(|b| -b).collect();
        for method in [Method::Oi, Method::Rpp, Method::Posit] {
            if method == Method::Rpp && !coplanar {
                continue;
            }
            match solve_pnp_all(&scene.object_points, &reversed, method, &unrefined(), None) {
                Ok(all) => {
                    for s in all {
                        assert!(s.pose.rotation.iter().all(|v| v.is_finite()), "{method}");
                        assert!(s.pose.translation.iter().all(|v| v.is_finite()), "{method}");
                        assert!(s.cost.is_finite());
                    }
                }
                Err(e) => assert!(!e.to_string().is_empty()),
            }
        }
    }
    // Degenerate samples straight into the solvers: no pose, no panic.
    let same = vec![Vector3::new(1.0, 2.0, 3.0); 5];
    let b = vec![Vector3::new(0.0, 0.0, 1.0); 5];
    assert!(oi::oi(&same, &b).is_empty());
    assert!(rpp::rpp(&same, &b).is_empty());
    assert!(posit::posit(&same, &b).is_empty());
    let nan = vec![Vector3::new(f64::NAN, 0.0, 1.0); 5];
    assert!(oi::oi(&nan, &nan).is_empty());
    assert!(rpp::rpp(&nan, &nan).is_empty());
    assert!(posit::posit(&nan, &nan).is_empty());
}

#[test]
fn methods_report_their_iterations() {
    let scene = sim::wang_zhao_scene(8, 1.0, true, None, 3).unwrap();
    for method in [Method::Oi, Method::Rpp, Method::Posit] {
        let s = solve_pnp(
            &scene.object_points,
            &scene.bearings(),
            method,
            &unrefined(),
            None,
        )
        .unwrap();
        assert!(
            s.stats.iter().any(|(name, _)| *name == "iterations"),
            "{method}: {:?}",
            s.stats
        );
    }
}
