//! Wang & Zhao 2019 (`Method::WangZhao`) through the public entry point: exactness on noise-free scenes of the
//! paper's protocol, the second minimum of the paper's Fig. 2 example, the bad-pose rate under 3 px noise for the
//! paper's exact variant and the improved one (EPnP and Levenberg-Marquardt from the truth for reference), the
//! report in the stats, and degenerate input.

use nalgebra::{Matrix3, Vector3};
use resect_core::estimate::{solve_pnp, solve_pnp_all, Method, SolveOptions};
use resect_core::metrics::attitude_error_deg;
use resect_core::pnp::wang_zhao::{objective_at, Threshold, WangZhaoOptions};
use resect_core::pose::{matrix_from_euler_yxz, photo_from_cv, Pose};
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::report::Stat;
use resect_core::sim;
use resect_core::ErrorKind;

mod common;
use common::{collinear_points, rotation_and_centre_error, stat, wang_zhao_camera};

fn options(wang_zhao: WangZhaoOptions) -> SolveOptions {
    SolveOptions {
        refine: false,
        wang_zhao,
        ..SolveOptions::default()
    }
}

/// Total and largest attitude steps over every run of a solution's stats (`iterations*` keys).
fn iterations(stats: &[(&str, Stat)]) -> (usize, usize) {
    stats
        .iter()
        .filter(|(k, _)| k.starts_with("iterations"))
        .fold((0, 0), |(sum, max), (_, v)| match v {
            Stat::Count(c) => (sum + c, max.max(*c)),
            _ => (sum, max),
        })
}

/// Worst rotation and relative position errors of the returned pose, how many scenes missed 1e-8, and how many
/// of those have no pose at 1e-8 in the whole returned list. Also prints the attitude steps over all runs.
fn noise_free_errors(scenes: &[(usize, bool, Option<f64>, u64)]) -> (f64, f64, usize, usize) {
    let (mut worst_r, mut worst_c, mut missed, mut lost) = (0.0f64, 0.0f64, 0, 0);
    let (mut steps, mut largest) = (0, 0);
    let opts = options(WangZhaoOptions::default());
    for &(n, coplanar, attitude, seed) in scenes {
        let s = sim::wang_zhao_scene(n, 0.0, coplanar, attitude, seed).unwrap();
        let bearings = s.bearings();
        let sol = solve_pnp(&s.object_points, &bearings, Method::WangZhao, &opts, None).unwrap();
        let (sum, max) = iterations(&sol.stats);
        steps += sum;
        largest = largest.max(max);
        let (er, ec) = rotation_and_centre_error(&s.pose_true, &sol.pose);
        worst_r = worst_r.max(er);
        worst_c = worst_c.max(ec);
        if er > 1e-8 || ec > 1e-8 {
            missed += 1;
            let all =
                solve_pnp_all(&s.object_points, &bearings, Method::WangZhao, &opts, None).unwrap();
            let found = all.iter().any(|a| {
                let (er, ec) = rotation_and_centre_error(&s.pose_true, &a.pose);
                er <= 1e-8 && ec <= 1e-8
            });
            if !found {
                lost += 1;
            }
            eprintln!(
                "n {n} coplanar {coplanar} attitude {attitude:?} seed {seed}: error {er:.2e} rad, {ec:.2e}; \
                 truth in the list: {found}; stats {:?}",
                sol.stats
            );
        }
    }
    eprintln!(
        "attitude steps over all runs: {steps} in {} scenes ({:.1} per scene), largest run {largest}",
        scenes.len(),
        steps as f64 / scenes.len() as f64
    );
    (worst_r, worst_c, missed, lost)
}

#[test]
fn noise_free_random_scenes_are_solved_exactly_without_refinement() {
    let scenes: Vec<_> = (0..200u64)
        .map(|k| (4 + (k as usize) % 12, k % 2 == 1, None, 1000 + k))
        .collect();
    let (wr, wc, missed, lost) = noise_free_errors(&scenes);
    eprintln!(
        "random attitudes: worst rotation error {wr:.2e} rad, worst relative position error {wc:.2e}, \
         {missed}/200 missed 1e-8, {lost} without the truth in the list"
    );
    // With the G columns alone 7 of 200 scenes were missed (6 non-coplanar at a minimum about 180 deg off in
    // roll, one coplanar at the planar ambiguity's second minimum, accepted for its small residual); the
    // gamma-flipped re-runs and the coplanar re-runs reach the truth in all of them.
    assert_eq!(missed, 0, "{missed} of 200 scenes missed the truth");
    assert_eq!(lost, 0);
}

#[test]
fn noise_free_attitudes_0_to_80_deg_are_solved_exactly() {
    let mut scenes = Vec::new();
    for a in (0..=80).step_by(10) {
        for k in 0..12u64 {
            scenes.push((4 + k as usize, k % 2 == 1, Some(a as f64), 7 * a as u64 + k));
        }
    }
    let (wr, wc, missed, lost) = noise_free_errors(&scenes);
    eprintln!(
        "attitudes 0-80 deg: worst rotation error {wr:.2e} rad, worst relative position error {wc:.2e}, \
         {missed}/{} missed 1e-8, {lost} without the truth in the list",
        scenes.len()
    );
    // With the G columns alone and the plain alternation 9 of 108 were missed (8 roll flips, one run at the
    // iteration cap); see the random-attitude test.
    assert_eq!(missed, 0, "{missed} of {} scenes missed", scenes.len());
    assert_eq!(lost, 0);
}

/// The paper's Fig. 2 model: the square (+-1, +-1, 0) seen from distance 3, the camera on the circle about the
/// model centre tilted by `beta` about the x axis (alpha = gamma = 0; by the square's symmetry the y axis gives the
/// same curve). Returns the local minima of `E(beta')` (eq. 14, the position optimal by eq. 13) on a 0.01 deg
/// grid of `beta'` in [-89, 89].
fn fig2_minima(beta_deg: f64) -> Vec<f64> {
    let points = vec![
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(1.0, -1.0, 0.0),
        Vector3::new(-1.0, 1.0, 0.0),
        Vector3::new(-1.0, -1.0, 0.0),
    ];
    let photo = |deg: f64| matrix_from_euler_yxz([0.0, deg.to_radians(), 0.0]);
    let truth = Pose::from_center(
        photo_from_cv(&photo(beta_deg)),
        photo(beta_deg).transpose() * Vector3::new(0.0, 0.0, 3.0),
    );
    let bearings: Vec<_> = points.iter().map(|p| truth.transform(p)).collect();
    let grid: Vec<f64> = (0..=17800).map(|k| -89.0 + 0.01 * k as f64).collect();
    let e: Vec<f64> = grid
        .iter()
        .map(|&d| {
            objective_at(&points, &bearings, &photo_from_cv(&photo(d)))
                .unwrap()
                .0
        })
        .collect();
    (1..grid.len() - 1)
        .filter(|&k| e[k] < e[k - 1] && e[k] <= e[k + 1])
        .map(|k| grid[k])
        .collect()
}

#[test]
fn fig2_second_minimum_appears_at_large_tilt() {
    // Paper: a second minimum at -38.42, -49.56, -58.26 deg for beta = 40, 50, 60 deg, none below 34.2 deg.
    for beta in [10.0, 20.0, 30.0, 34.0, 40.0, 50.0] {
        let m = fig2_minima(beta);
        eprintln!("beta {beta}: minima {m:?}");
        assert_eq!(m.len(), 1, "beta {beta}: {m:?}");
        assert!((m[0] - beta).abs() < 0.011, "beta {beta}: {m:?}");
    }
    let onset = (500..=560)
        .map(|k| k as f64 * 0.1)
        .find(|&b| fig2_minima(b).len() > 1)
        .unwrap();
    eprintln!("second minimum from beta = {onset:.1} deg (paper: 34.2)");
    for (beta, paper) in [(60.0, -58.26), (70.0, f64::NAN), (80.0, f64::NAN)] {
        let m = fig2_minima(beta);
        eprintln!("beta {beta}: minima {m:?} (paper {paper})");
        assert_eq!(m.len(), 2, "beta {beta}: {m:?}");
        assert!((m[1] - beta).abs() < 0.011, "beta {beta}: {m:?}");
        // The second minimum lies near -beta, on the other side of the plane normal.
        assert!((m[0] + beta).abs() < 6.0, "beta {beta}: {m:?}");
        if paper.is_finite() {
            assert!((m[0] - paper).abs() < 4.0, "beta {beta}: {m:?} vs {paper}");
        }
    }
}

/// A bad pose of the crane paper's Fig. 10 sense: e_att >= 10 deg (or NaN).
fn is_bad(e_att_deg: f64) -> bool {
    e_att_deg.is_nan() || e_att_deg >= 10.0
}

struct Rates {
    bad: [usize; 4],
    trials: usize,
    fired_paper: usize,
    fired_improved: usize,
}

/// Bad-pose counts (e_att >= 10 deg) of [paper variant, improved variant, EPnP, LM from the truth].
fn noisy_rates(coplanar: bool, trials: usize) -> Rates {
    let camera = wang_zhao_camera();
    let paper = options(WangZhaoOptions::paper());
    let improved = options(WangZhaoOptions::default());
    let mut rates = Rates {
        bad: [0; 4],
        trials,
        fired_paper: 0,
        fired_improved: 0,
    };
    let fired = |stats: &[(&str, Stat)]| {
        stats
            .iter()
            .any(|(k, v)| *k == "local_minimum" && *v == Stat::Text("true".into()))
    };
    for seed in 0..trials as u64 {
        let s = sim::wang_zhao_scene(4, 3.0, coplanar, None, 5000 + seed).unwrap();
        let bearings = s.bearings();
        let att = |r: &Matrix3<f64>| attitude_error_deg(&s.pose_true.rotation, r);
        let run = |o: &SolveOptions, m: Method| {
            solve_pnp(&s.object_points, &bearings, m, o, None)
                .ok()
                .map(|sol| (att(&sol.pose.rotation), sol.stats))
        };
        let p = run(&paper, Method::WangZhao);
        let i = run(&improved, Method::WangZhao);
        let e = run(&paper, Method::Epnp);
        let lm = refine_reprojection(
            &s.pose_true,
            &s.object_points,
            &s.pixels,
            &camera,
            &LmOptions::default(),
        );
        for (k, r) in [&p, &i, &e].iter().enumerate() {
            if r.as_ref().is_none_or(|r| is_bad(r.0)) {
                rates.bad[k] += 1;
            }
        }
        if is_bad(att(&lm.pose.rotation)) {
            rates.bad[3] += 1;
        }
        rates.fired_paper += usize::from(p.as_ref().is_some_and(|r| fired(&r.1)));
        rates.fired_improved += usize::from(i.as_ref().is_some_and(|r| fired(&r.1)));
    }
    rates
}

fn check_noisy(coplanar: bool) {
    let r = noisy_rates(coplanar, 300);
    let pct = |k: usize| 100.0 * k as f64 / r.trials as f64;
    eprintln!(
        "coplanar {coplanar}, n = 4, 3 px, {} scenes: bad poses (e_att >= 10 deg) paper {:.1}%, improved {:.1}%, \
         EPnP {:.1}%, LM from the truth {:.1}%; local-minimum test fired: paper {:.1}%, improved {:.1}%",
        r.trials,
        pct(r.bad[0]),
        pct(r.bad[1]),
        pct(r.bad[2]),
        pct(r.bad[3]),
        pct(r.fired_paper),
        pct(r.fired_improved)
    );
    assert!(
        r.bad[1] <= r.bad[0],
        "improved {} worse than paper {}",
        r.bad[1],
        r.bad[0]
    );
}

#[test]
fn noisy_non_coplanar_improved_is_no_worse_than_the_paper() {
    check_noisy(false);
}

#[test]
fn noisy_coplanar_improved_is_no_worse_than_the_paper() {
    check_noisy(true);
}

#[test]
fn stats_report_the_path_and_iterations() {
    let s = sim::wang_zhao_scene(6, 0.0, false, Some(10.0), 3).unwrap();
    let sol = solve_pnp(
        &s.object_points,
        &s.bearings(),
        Method::WangZhao,
        &options(WangZhaoOptions::default()),
        None,
    )
    .unwrap();
    let get = |key: &str| stat(&sol.stats, key);
    assert_eq!(get("path"), Some(Stat::Text("first pose accepted".into())));
    assert_eq!(get("local_minimum"), Some(Stat::Text("false".into())));
    assert!(matches!(get("iterations"), Some(Stat::Count(k)) if k > 0));
    assert!(matches!(get("objective"), Some(Stat::Value(e)) if e < 1e-20));
    // A threshold nothing passes makes the test fire and every G column run.
    let never = WangZhaoOptions {
        objective_threshold: Threshold::Paper(-1.0),
        ..WangZhaoOptions::default()
    };
    let sol = solve_pnp(
        &s.object_points,
        &s.bearings(),
        Method::WangZhao,
        &options(never),
        None,
    )
    .unwrap();
    let get = |key: &str| stat(&sol.stats, key);
    assert_eq!(get("local_minimum"), Some(Stat::Text("true".into())));
    for key in ["iterations_g1", "iterations_g2", "iterations_g3"] {
        assert!(
            matches!(get(key), Some(Stat::Count(_))),
            "{key}: {:?}",
            sol.stats
        );
    }
    assert!(
        matches!(get("path"), Some(Stat::Text(p)) if p.starts_with("G column") || p == "first pose kept")
    );
    assert!(rotation_and_centre_error(&s.pose_true, &sol.pose).0 < 1e-8);
}

#[test]
fn degenerate_input_gives_an_error_or_a_finite_pose() {
    let line: Vec<_> = collinear_points();
    let b: Vec<_> = line
        .iter()
        .map(|p| p + Vector3::new(0.0, 0.0, 5.0))
        .collect();
    let err = solve_pnp(&line, &b, Method::WangZhao, &SolveOptions::default(), None).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Degenerate);

    for seed in 0..20 {
        let s = sim::wang_zhao_scene(6, 1.0, seed % 2 == 0, None, seed).unwrap();
        let mut bearings = s.bearings();
        // Points behind the camera: some or all bearings reversed.
        for (k, b) in bearings.iter_mut().enumerate() {
            if k % 2 == 0 || seed % 5 == 0 {
                *b = -*b;
            }
        }
        for refine in [false, true] {
            let o = SolveOptions {
                refine,
                ..SolveOptions::default()
            };
            if let Ok(sol) = solve_pnp(&s.object_points, &bearings, Method::WangZhao, &o, None) {
                assert!(sol
                    .pose
                    .rotation
                    .iter()
                    .chain(sol.pose.translation.iter())
                    .all(|v| v.is_finite()));
                assert!(sol.cost.is_finite());
            }
        }
        // Every bearing the same line of sight.
        let same = vec![Vector3::z(); 6];
        if let Ok(sol) = solve_pnp(
            &s.object_points,
            &same,
            Method::WangZhao,
            &SolveOptions::default(),
            None,
        ) {
            assert!(sol.pose.translation.iter().all(|v| v.is_finite()));
        }
    }
}
