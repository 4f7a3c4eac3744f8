//! Timing of the generalized `auto` and of its fast path's stages on Chen & Chang's protocol at n = 50
//! (`cargo run --release --example gpnp_timing`): medians over repeated calls, microseconds.

use resect_core::gpnp::point_to_ray::{refine_angular, AngularRays};
use resect_core::gpnp::{auto_fast, np3p::np3p, solve_gpnp, Frame, GpnpMethod, GpnpOptions};
use resect_core::sim::chen_chang_scene;
use std::hint::black_box;
use std::time::Instant;

/// The median and (after a slash in the output) the fastest call: the machine may be shared.
fn median_us<T>(reps: usize, mut f: impl FnMut() -> T) -> Timing {
    black_box(f());
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            black_box(f());
            t0.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(f64::total_cmp);
    Timing(t[reps / 2], t[0])
}

struct Timing(f64, f64);

impl std::fmt::Display for Timing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:8.2} / {:8.2}", self.0, self.1)
    }
}

fn main() {
    let reps = 2000;
    let s = chen_chang_scene(50, 50.0, 0.5, (10.0, 500.0), 900).unwrap();
    let (pts, rays) = (&s.object_points, &s.rays);
    let options = GpnpOptions::default();
    if std::env::args().nth(1).as_deref() == Some("loop") {
        // `loop`: the fast path for five seconds, for a profiler.
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < 5.0 {
            black_box(solve_gpnp(pts, rays, GpnpMethod::Auto, &options).unwrap());
        }
        return;
    }
    let full = GpnpOptions {
        noise_sigma: Some(1e-100),
        ..GpnpOptions::default()
    };
    println!(
        "solve_gpnp auto       {}",
        median_us(reps, || solve_gpnp(pts, rays, GpnpMethod::Auto, &options)
            .unwrap())
    );
    println!(
        "solve_gpnp auto, full {}",
        median_us(200, || solve_gpnp(pts, rays, GpnpMethod::Auto, &full)
            .unwrap())
    );
    let frame = Frame::new(pts, rays).unwrap();
    println!(
        "frame + normalize     {}",
        median_us(reps, || {
            let f = Frame::new(pts, rays).unwrap();
            (f.points(pts), f.rays(rays))
        })
    );
    let (xs, nr) = (frame.points(pts), frame.rays(rays));
    let t = [0, 17, 33];
    let (p, c, v) = (
        t.map(|m| xs[m]),
        t.map(|m| nr.origins[m]),
        t.map(|m| nr.directions[m]),
    );
    println!(
        "np3p (one triple)     {}",
        median_us(reps, || np3p(&p, (&c, &v)))
    );
    let objective = AngularRays::new(&xs, &nr);
    println!(
        "fast_starts           {}",
        median_us(reps, || auto_fast::fast_starts(&objective, &xs, &nr, 1))
    );
    let start = auto_fast::fast_starts(&objective, &xs, &nr, 1)[0];
    let lm = Default::default();
    let r = refine_angular(&start, &xs, &nr, &lm);
    println!(
        "refine_angular        {}  ({} iterations)",
        median_us(reps, || refine_angular(&start, &xs, &nr, &lm)),
        r.iterations
    );
    println!(
        "AngularRays::refine   {}  ({} iterations)",
        median_us(reps, || objective.refine(&start, &lm)),
        objective.refine(&start, &lm).unwrap().2
    );
    println!(
        "AngularRays::linearize{}",
        median_us(reps, || objective.linearize(&r.pose))
    );
    println!(
        "AngularRays::new      {}",
        median_us(reps, || AngularRays::new(&xs, &nr))
    );
    println!(
        "AngularRays::cost     {}",
        median_us(reps, || objective.cost(&r.pose))
    );
    println!(
        "fast_minima           {}",
        median_us(reps, || auto_fast::fast_minima(&objective, &xs, &nr, &lm))
    );
}
