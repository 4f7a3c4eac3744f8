//! The time of `auto` on small crane scenes, for profiling: each call timed alone, median and mean per call,
//! the slowest calls and the share of fast answers:
//! `cargo run --release --example small_n_timing -- N REPEATS [SIGMA] [3d|plane] [given|none]`
//! (defaults 4, 20, 1 px, 3d, none: the noise not given to `auto`).

use resect_core::camera::CameraModel;
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::sim::wang_zhao_scene;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(4);
    let repeats: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20);
    let sigma: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1.0);
    let coplanar = args.next().as_deref() == Some("plane");
    let given = args.next().as_deref() == Some("given");
    let scenes: Vec<_> = (0..100u64)
        .map(|k| wang_zhao_scene(n, sigma, coplanar, None, 1000 * n as u64 + k).unwrap())
        .collect();
    let options = SolveOptions {
        noise_sigma: given.then_some(sigma),
        ..SolveOptions::default()
    };
    let mut times = Vec::with_capacity(repeats * scenes.len());
    let mut fast = 0;
    for _ in 0..repeats {
        for s in &scenes {
            let bearings = s.bearings();
            let obs = Some((&s.camera as &dyn CameraModel, s.pixels.as_slice()));
            let t = Instant::now();
            let found =
                solve_pnp(&s.object_points, &bearings, Method::Auto, &options, obs).unwrap();
            times.push(t.elapsed().as_secs_f64() * 1e6);
            fast += usize::from(format!("{:?}", found.stats).contains("fast"));
        }
    }
    let calls = times.len() as f64;
    let mean = times.iter().sum::<f64>() / calls;
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q) as usize];
    println!(
        "n {n} sigma {sigma} {} {}: median {:.1} us, mean {mean:.1} us (mean / median {:.2}), p99 {:.0} us, \
         max {:.0} us, fast path {:.1} %",
        if coplanar { "plane" } else { "3d" },
        if given { "given" } else { "none" },
        at(0.5),
        mean / at(0.5),
        at(0.99),
        at(1.0),
        100.0 * fast as f64 / calls
    );
}
