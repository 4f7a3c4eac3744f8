//! Timing of the central `auto` on the crane paper's scenes (`cargo run --release --example auto_timing -- N REPS
//! SCENES`, defaults 200, 20000, 10): the median microseconds per call over REPS calls spread over SCENES scenes of N
//! points at 1 px, the rays handed over as the binding does (a pinhole's `(x, y, 1)`), and the mean number of
//! refinement steps. The machine may be shared: compare two builds by running them in turns, several times each.

use resect_core::camera::{Camera, CameraModel};
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::sim::wang_zhao_scene;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let arg = |i: usize, default: usize| {
        std::env::args()
            .nth(i)
            .map(|a| a.parse().expect("a whole number"))
            .unwrap_or(default)
    };
    let (n, reps, scenes) = (arg(1, 200), arg(2, 20000), arg(3, 10).max(1));
    let options = SolveOptions::default();
    let mut times = Vec::with_capacity(reps);
    let mut steps = 0;
    for k in 0..scenes {
        let s = wang_zhao_scene(n, 1.0, false, None, (1000 * n + k) as u64).expect("a scene");
        let c = s.camera;
        let full = Camera::pinhole(c.fx, c.fy, c.cx, c.cy, c.skew).expect("a pinhole");
        let rays = full.directions_all(&s.pixels).expect("rays");
        let observations = Some((&c as &dyn CameraModel, s.pixels.as_slice()));
        for _ in 0..reps / scenes {
            let t0 = Instant::now();
            let found = solve_pnp(
                &s.object_points,
                &rays,
                Method::Auto,
                &options,
                observations,
            );
            times.push(t0.elapsed().as_secs_f64() * 1e6);
            steps += found.as_ref().map_or(0, |f| f.iterations);
            black_box(found).expect("a pose");
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "n = {n}: {:.2} us per call (median of {}), {:.1} refinement steps",
        times[times.len() / 2],
        times.len(),
        steps as f64 / times.len().max(1) as f64
    );
}
