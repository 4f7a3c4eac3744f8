//! Timing of the generalized `auto` and of its fast path's stages on Chen & Chang's protocol at n = 50
//! (`cargo run --release --example gpnp_timing`): medians over repeated calls, microseconds.

use resect_core::estimate::generalized::fast::FastPath;
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::geometry::frame::Frame;
use resect_core::geometry::shape::widest_triple;
use resect_core::gpnp::np3p::np3p;
use resect_core::refine::rays::{normalized_rays, refine_angular, AngularRays};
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
    // The scenes of `resect bench speed`'s gpnp part (seeds 900-909), each call timed.
    let scenes: Vec<_> = (0..10)
        .map(|k| chen_chang_scene(50, 50.0, 0.5, (10.0, 500.0), 900 + k).unwrap())
        .collect();
    let mut each: Vec<f64> = Vec::new();
    for g in &scenes {
        for _ in 0..200 {
            let t0 = Instant::now();
            black_box(solve_gpnp(&g.object_points, &g.rays, GpnpMethod::Auto, &options).unwrap());
            each.push(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    each.sort_by(f64::total_cmp);
    println!(
        "solve_gpnp auto, bench scenes {:8.2} / {:8.2}",
        each[each.len() / 2],
        each[0]
    );
    let full = GpnpOptions {
        noise_sigma: Some(1e-100),
        ..GpnpOptions::default()
    };
    let auto = || solve_gpnp(pts, rays, GpnpMethod::Auto, &options).unwrap();
    println!("solve_gpnp auto        {}", median_us(reps, auto));
    let forced = || solve_gpnp(pts, rays, GpnpMethod::Auto, &full).unwrap();
    println!("solve_gpnp auto, full  {}", median_us(200, forced));
    let frame = Frame::of_points_and_origins(pts, &rays.origins).unwrap();
    let normalize = || {
        let f = Frame::of_points_and_origins(pts, &rays.origins).unwrap();
        (f.apply_all(pts), normalized_rays(&f, rays))
    };
    println!("frame + normalize      {}", median_us(reps, normalize));
    let (xs, nr) = (frame.apply_all(pts), normalized_rays(&frame, rays));
    let t = widest_triple(&xs).unwrap();
    let (p, c, v) = (
        t.map(|m| xs[m]),
        t.map(|m| nr.origins[m]),
        t.map(|m| nr.directions[m]),
    );
    println!(
        "np3p (widest triple)   {}",
        median_us(reps, || np3p(&p, (&c, &v)))
    );
    // An octic with four real roots in [-3, 7] and a bound of its roots near 100 (as NP3P's in the normalized frame).
    let octic = [-3.0f64, 0.5, 2.0, 7.0].iter().fold(
        resect_core::geometry::poly::mul(&[1.0, 0.0, 1.0], &[5.0, 2.0, 1.0]),
        |p, r| resect_core::geometry::poly::mul(&p, &[-r, 1.0]),
    );
    println!(
        "real_roots (octic)     {}",
        median_us(reps, || resect_core::geometry::poly::real_roots(&octic))
    );
    let lm = Default::default();
    let fast = FastPath::new(&xs, &nr);
    println!(
        "FastPath::new          {}",
        median_us(reps, || FastPath::new(&xs, &nr))
    );
    println!(
        "first_minima           {}",
        median_us(reps, || fast.first_minima(&lm))
    );
    let minima = fast.first_minima(&lm);
    let objective = AngularRays::new(&xs, &nr);
    let start = np3p(&p, (&c, &v))
        .into_iter()
        .min_by(|a, b| objective.cost(a).total_cmp(&objective.cost(b)))
        .unwrap();
    let iterations = refine_angular(&start, &xs, &nr, &lm).iterations;
    println!(
        "refine_angular         {}  ({iterations} iterations)",
        median_us(reps, || refine_angular(&start, &xs, &nr, &lm))
    );
    println!(
        "AngularRays::refine    {}",
        median_us(reps, || objective.refine(&start, &lm))
    );
    println!(
        "AngularRays::cost      {}",
        median_us(reps, || objective.cost(&minima[0].pose))
    );
    println!(
        "fit_holds              {}",
        median_us(reps, || fast.fit_holds(&minima, 0.01))
    );
}
