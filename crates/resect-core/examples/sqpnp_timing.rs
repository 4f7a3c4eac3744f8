//! SQPnP alone (`pnp::sqpnp::sqpnp`, no refinement) on 200 crane scenes per case, sigma 1 px: median, mean and
//! largest time per call and the minima it returns: `cargo run --release --example sqpnp_timing`.

use resect_core::pnp::sqpnp::sqpnp;
use resect_core::sim::wang_zhao_scene;
use std::time::Instant;

fn main() {
    for (n, coplanar) in [
        (4, false),
        (4, true),
        (6, false),
        (8, true),
        (50, false),
        (50, true),
    ] {
        let mut times = Vec::new();
        let mut minima = 0;
        for k in 0..200u64 {
            let s = wang_zhao_scene(n, 1.0, coplanar, None, 500 + k).unwrap();
            let bearings = s.bearings();
            let t = Instant::now();
            minima += sqpnp(&s.object_points, &bearings).len();
            times.push(t.elapsed().as_secs_f64() * 1e6);
        }
        times.sort_by(|a, b| a.total_cmp(b));
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        println!(
            "n {n:3} coplanar {coplanar:5}: median {:.1} us, mean {mean:.1}, max {:.1}; {:.2} minima per call",
            times[times.len() / 2],
            times[times.len() - 1],
            minima as f64 / times.len() as f64
        );
    }
}
