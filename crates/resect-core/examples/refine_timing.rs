//! Timing of the pinhole refinement alone, where the SIMD kernels run (`cargo run --release --example
//! refine_timing -- N REPS`, defaults 200, 20000): the median microseconds of one Levenberg-Marquardt refinement on
//! pixels from 1 degree off, on a crane paper scene of N points at 1 px. The kernel is the widest the processor
//! runs, or the one `RESECT_PINHOLE_KERNEL` names (`sse2`, `avx2`), printed with the figure; compare
//! kernels by running them in turns, several times each.

use nalgebra::Vector3;
use resect_core::pose::{matrix_from_rvec, Pose};
use resect_core::refine::pinhole::Kernel;
use resect_core::refine::{refine_reprojection, LmOptions};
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
    let (n, reps) = (arg(1, 200), arg(2, 20000).max(1));
    let s = wang_zhao_scene(n, 1.0, false, None, 20 + n as u64).expect("a scene");
    let off = matrix_from_rvec(&(Vector3::new(1.0, -1.0, 0.5).normalize() * 1f64.to_radians()));
    let start = Pose::new(off * s.pose_true.rotation, s.pose_true.translation);
    let options = LmOptions::default();
    let mut times = Vec::with_capacity(reps);
    let mut steps = 0;
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = refine_reprojection(&start, &s.object_points, &s.pixels, &s.camera, &options);
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        steps += r.iterations;
        black_box(r);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "n = {n}, kernel {:?}: {:.2} us per refinement (median of {reps}), {:.1} steps",
        Kernel::active(),
        times[reps / 2],
        steps as f64 / reps as f64
    );
}
