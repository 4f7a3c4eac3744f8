//! The time of each solver behind the starts of `auto`'s full search on small crane scenes (sigma 1 px), on the
//! points and bearings as given: `cargo run --release --example full_starts_timing -- [N] [3d|plane]`.

use resect_core::estimate::Method;
use resect_core::sim::wang_zhao_scene;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(4);
    let coplanar = args.next().as_deref() == Some("plane");
    let scenes: Vec<_> = (0..200u64)
        .map(|k| wang_zhao_scene(n, 1.0, coplanar, None, 700 + k).unwrap())
        .collect();
    for method in [
        Method::Epnp,
        Method::Sqpnp,
        Method::WangZhao,
        Method::Dlt,
        Method::P3p,
        Method::Ippe,
        Method::Rpp,
        Method::Auto,
    ] {
        let mut times = Vec::new();
        let mut poses = 0;
        for s in &scenes {
            let bearings: Vec<_> = s.bearings().iter().map(|b| b.normalize()).collect();
            let t = Instant::now();
            poses += method.solve(&s.object_points, &bearings).len();
            times.push(t.elapsed().as_secs_f64() * 1e6);
        }
        times.sort_by(f64::total_cmp);
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        println!(
            "n {n} {}: {:10} median {:7.1} us, mean {mean:7.1} us, {:.2} poses per call",
            if coplanar { "plane" } else { "3d" },
            method.name(),
            times[times.len() / 2],
            poses as f64 / times.len() as f64
        );
    }
}
