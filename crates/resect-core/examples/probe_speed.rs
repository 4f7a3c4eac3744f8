use resect_core::pnp::{self, Method, SolveOptions};
use std::time::Instant;
fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(200);
    let reps: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let sc = resect_core::sim::wang_zhao_scene(n, 1.0, false, None, 7).unwrap();
    let b = sc.bearings();
    let cam = sc.camera;
    let opts = SolveOptions::default();
    if std::env::var("ITERS").is_ok() {
        for seed in 0..5 {
            let sc = resect_core::sim::wang_zhao_scene(n, 1.0, false, None, seed).unwrap();
            let all = pnp::solve_pnp_all(&sc.object_points, &sc.bearings(), Method::Auto, &opts, Some((&sc.camera, &sc.pixels))).unwrap();
            for s in &all { print!("({} {} {:.3}) ", s.iterations, s.converged, s.cost); }
            println!();
            for c in &all[0].candidates {
                let r = resect_core::refine::refine_reprojection(c, &sc.object_points, &sc.pixels, &sc.camera, &Default::default());
                print!("[{} {:?}] ", r.iterations, r.termination);
            }
            println!();
        }
    }
    let t = Instant::now();
    let mut it = 0;
    for _ in 0..reps {
        let s = pnp::solve_pnp(&sc.object_points, &b, Method::Auto, &opts, Some((&cam, &sc.pixels))).unwrap();
        it += s.iterations;
        if it == s.iterations { println!("{:?}", s.stats); }
    }
    let per = t.elapsed().as_secs_f64() / reps as f64 * 1e6;
    println!("n={n} auto {per:.1} us, iterations {}", it / reps);
}
#[allow(dead_code)]
fn iters() {}
