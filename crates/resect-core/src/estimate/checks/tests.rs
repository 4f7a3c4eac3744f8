//! Tests of the input checks.

use super::*;

fn duplicate(points: &[Vector3<f64>]) -> Option<(usize, usize)> {
    find_duplicate(points, &scan(points))
}

#[test]
fn duplicates_are_found_with_their_indices() {
    let pts: Vec<_> = (0..10)
        .map(|i| Vector3::new((i % 3) as f64, i as f64, 0.5))
        .collect();
    assert_eq!(duplicate(&pts), None);
    let mut dup = pts.clone();
    dup[7] = dup[2];
    assert_eq!(duplicate(&dup), Some((2, 7)));
    // many points, spread and bunched (one plane and one line of equal keys), and a near-duplicate
    let mut rng = crate::rng::Rng::new(5);
    let spread: Vec<_> = (0..500)
        .map(|_| {
            Vector3::new(
                rng.uniform_in(-9.0, 9.0),
                rng.uniform_in(-9.0, 9.0),
                rng.uniform_in(0.0, 1.0),
            )
        })
        .collect();
    let bunched: Vec<_> = (0..300)
        .map(|i| Vector3::new(i as f64, -1.5 * i as f64, 0.0))
        .collect();
    for cloud in [spread, bunched] {
        assert_eq!(duplicate(&cloud), None);
        let mut near = cloud.clone();
        near[250] = near[40] + Vector3::new(1e-14, 0.0, 0.0);
        near[270] = near[260];
        assert_eq!(duplicate(&near), Some((40, 250)));
    }
}

#[test]
fn near_duplicates_are_found_wherever_the_bucket_boundaries_fall() {
    // one pair closer than the tolerance, in a random direction, at a random place: the buckets' check must
    // agree with a comparison of every pair, whichever buckets the two keys fall in
    let mut rng = crate::rng::Rng::new(17);
    for trial in 0..300 {
        let n = 5 + trial % 60;
        let mut pts: Vec<_> = (0..n)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()))
            .collect();
        let (i, j) = (rng.below(n), rng.below(n));
        let before = scan(&pts);
        let tol = 1e-12 * before.extent;
        let direction = Vector3::from(KEY_DIRECTION);
        let inner = before.keys[i] > before.low && before.keys[i] < before.high;
        if i != j && trial % 2 == 0 && inner {
            // every other trial: the pair across a bucket boundary (the keys' range unchanged)
            let width = (before.high - before.low) / (BUCKETS_PER_POINT * n) as f64;
            let middle = ((before.keys[i] - before.low) / width).floor() + 0.5;
            let boundary = before.low + middle * width - 0.3 * tol;
            pts[i] += direction * (boundary - before.keys[i]);
            pts[j] = pts[i] + direction * (0.9 * tol);
        } else if i != j {
            let random = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
            pts[j] = pts[i] + random * (0.9 * tol);
        }
        let brute = (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .find(|&(a, b)| (pts[a] - pts[b]).norm() <= 1e-12 * scan(&pts).extent);
        assert_eq!(duplicate(&pts), brute, "trial {trial}");
    }
}

#[test]
fn the_frame_is_the_similarity_and_covariance_of_the_cloud() {
    let mut rng = crate::rng::Rng::new(9);
    let pts: Vec<_> = (0..57)
        .map(|_| {
            Vector3::new(
                rng.uniform_in(-3.0, 5.0),
                rng.uniform_in(1e4, 1e4 + 2.0),
                rng.uniform_in(-1.0, 0.0),
            )
        })
        .collect();
    let (sim, normalized, cov) = normalize(&pts, &scan(&pts)).unwrap();
    let reference = Frame::normalizing(&pts, MEAN_DISTANCE).unwrap();
    assert!((sim.world_centre - reference.world_centre).norm() < 1e-12 * 1e4);
    assert!((sim.scale / reference.scale - 1.0).abs() < 1e-12);
    for (a, p) in normalized.iter().zip(&pts) {
        assert!((a - reference.apply(p)).norm() < 1e-9);
    }
    let (flat, thin) = shapes_of_covariance(&cov);
    let (flat_ref, thin_ref) = shape_ratios(&pts);
    assert!((flat - flat_ref).abs() < 1e-9 && (thin - thin_ref).abs() < 1e-9);
}

#[test]
fn the_first_non_finite_object_point_is_named() {
    let mut rng = crate::rng::Rng::new(2);
    let mut pts: Vec<_> = (0..11)
        .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()))
        .collect();
    let bs = vec![Vector3::new(0.0, 0.0, 1.0); 11];
    assert!(prepare(&pts, &bs, Method::Auto, None).is_ok());
    for (i, bad) in [(10, f64::NAN), (4, f64::INFINITY), (8, f64::NEG_INFINITY)] {
        let kept = pts[i].y;
        pts[i].y = bad;
        assert!(!scan(&pts).finite);
        let err = prepare(&pts, &bs, Method::Auto, None)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains(&format!("object_points[{i}]")), "{err}");
        pts[i].y = kept;
    }
    // huge but finite coordinates are finite
    let huge: Vec<_> = pts
        .iter()
        .map(|_| Vector3::new(1e300, -1e300, 1e300))
        .collect();
    assert!(scan(&huge).finite);
}

#[test]
fn the_first_bad_bearing_is_named() {
    let mut bs = vec![Vector3::new(0.1, 0.2, 1.0); 6];
    bs[3] = Vector3::zeros();
    bs[4] = Vector3::new(f64::NAN, 0.0, 1.0);
    let err = check_bearings(&bs).unwrap_err().to_string();
    assert!(err.contains("bearings[3]"), "{err}");
    bs[3] = Vector3::new(0.0, 0.0, -2.0);
    bs[4] = Vector3::new(3.0, 4.0, 0.0);
    assert_eq!(check_bearings(&bs).unwrap(), (false, 4));
    let unit = scaled_to_unit(&bs);
    assert!(unit.iter().all(|b| (b.norm() - 1.0).abs() < 1e-15));
    assert_eq!(check_bearings(&unit).unwrap(), (true, 4));
    assert!((unit[4] - Vector3::new(0.6, 0.8, 0.0)).norm() < 1e-15);
    // squares past the range of f64, both ways
    let extreme = [
        Vector3::new(3e200, 0.0, -4e200),
        Vector3::new(0.0, 3e-200, 4e-200),
    ];
    assert!(!check_bearings(&extreme).unwrap().0);
    let unit = scaled_to_unit(&extreme);
    assert!((unit[0] - Vector3::new(0.6, 0.0, -0.8)).norm() < 1e-15);
    assert!((unit[1] - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15);
}

#[test]
fn distinct_positions_keep_the_first_row_of_each_position() {
    // random clouds with copies and near-copies (closer than the tolerance) of random rows, and clusters of many
    // copies (the sort path): the rows kept are the first of each position, as a comparison of every pair says
    let mut rng = crate::rng::Rng::new(23);
    for trial in 0..200 {
        let n = 6 + trial % 50;
        let mut pts: Vec<_> = (0..n)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()))
            .collect();
        assert_eq!(distinct_positions(&pts, &scan(&pts)), None);
        let copies = 1 + rng.below(if trial % 5 == 0 { 40 } else { 4 });
        for _ in 0..copies {
            let i = rng.below(pts.len());
            let nudge = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 1e-14;
            let at = rng.below(pts.len() + 1);
            pts.insert(at, pts[i] + nudge);
        }
        let tol = 1e-12 * scan(&pts).extent;
        let brute: Vec<usize> = (0..pts.len())
            .filter(|&j| !(0..j).any(|i| (pts[i] - pts[j]).norm() <= tol))
            .collect();
        let found = distinct_positions(&pts, &scan(&pts)).expect("a repeat");
        assert_eq!(found, brute, "trial {trial}");
        assert_eq!(distinct_count(&pts), brute.len());
    }
}
