//! The time of `auto` on small crane scenes (sigma 1 px, no sigma given), for profiling:
//! `cargo run --release --example small_n_timing -- N REPEATS`.

use resect_core::camera::CameraModel;
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::sim::wang_zhao_scene;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(4);
    let repeats: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20);
    let scenes: Vec<_> = (0..100u64)
        .map(|k| wang_zhao_scene(n, 1.0, false, None, 1000 * n as u64 + k).unwrap())
        .collect();
    let options = SolveOptions::default();
    let t = Instant::now();
    let mut fast = 0;
    for _ in 0..repeats {
        for s in &scenes {
            let bearings = s.bearings();
            let obs = Some((&s.camera as &dyn CameraModel, s.pixels.as_slice()));
            let found =
                solve_pnp(&s.object_points, &bearings, Method::Auto, &options, obs).unwrap();
            fast += usize::from(format!("{:?}", found.stats).contains("fast"));
        }
    }
    let calls = (repeats * scenes.len()) as f64;
    println!(
        "n {n}: {:.1} us per call, fast path {:.0} %",
        t.elapsed().as_secs_f64() * 1e6 / calls,
        100.0 * fast as f64 / calls
    );
}
