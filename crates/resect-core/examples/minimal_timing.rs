//! The time of the small closed-form minimal solvers (P3P, UP2P, UGP2P, UGP3PS) on random noise-free problems
//! shared with a peer through files (`bench/native/run.sh` runs PoseLib's C++ on the same ones):
//! `cargo run --release --example minimal_timing -- write DIR` writes `DIR/p3p.bin` and `DIR/upright.bin`;
//! `cargo run --release --example minimal_timing -- time DIR [ROUNDS [SOLVER]]` prints, per solver (or only
//! `SOLVER`) and round, the wall time
//! per call (steady clock, as the peer's harness) and the mean number of solutions.
//!
//! Files (little-endian `f64`, 100,000 problems each):
//! - `p3p.bin`: a random camera and three points uniform in the box `|x|, |y| <= 2`, `1 <= z <= 6` in front of
//!   it; per problem the three unit bearings, then the three world points.
//! - `upright.bin`: PoseLib's protocol for its upright solvers, gravity along +y in both frames: a turn about
//!   y, `t` in `[-1, 1]^3`, bearings in a 70 degree field of view at depths in `[0.1, 10]`, ray origins standard
//!   normal, a scale `s` in `[0.1, 10]` (`R X + t = s o + depth b`). Per problem the three origins `o`, the three
//!   unit bearings `b`, then three sets of three world points: central (`o = 0`), generalized (`s = 1`) and
//!   generalized with the scale.

use nalgebra::{Matrix3, Vector3};
use resect_core::gpnp::{ugp2p::ugp2p, ugp3ps::ugp3ps};
use resect_core::pnp::{p3p::p3p, up2p::up2p};
use resect_core::pose::Pose;
use resect_core::rng::Rng;
use std::hint::black_box;
use std::io::{Read, Write};
use std::time::Instant;

const PROBLEMS: usize = 100_000;
/// The one solver to time, if given.
static ONLY: std::sync::OnceLock<String> = std::sync::OnceLock::new();

type V3 = Vector3<f64>;

fn random_triple(rng: &mut Rng) -> [V3; 6] {
    let center = V3::new(
        rng.uniform_in(-10.0, 10.0),
        rng.uniform_in(-10.0, 10.0),
        rng.uniform_in(-10.0, 10.0),
    );
    let inv = Pose::from_center(rng.rotation(), center).inverse();
    let cam: [V3; 3] = std::array::from_fn(|_| {
        V3::new(
            rng.uniform_in(-2.0, 2.0),
            rng.uniform_in(-2.0, 2.0),
            rng.uniform_in(1.0, 6.0),
        )
    });
    let (b, w) = (cam.map(|p| p.normalize()), cam.map(|p| inv.transform(&p)));
    [b[0], b[1], b[2], w[0], w[1], w[2]]
}

fn random_upright(rng: &mut Rng) -> [V3; 15] {
    let angle = rng.uniform_in(-1.0, 1.0) * std::f64::consts::PI;
    let (c, s) = (angle.cos(), angle.sin());
    let r = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
    let t = V3::from_fn(|_, _| rng.uniform_in(-1.0, 1.0));
    let scale = rng.uniform_in(0.1, 10.0);
    let half = 35f64.to_radians().tan();
    let mut v = [V3::zeros(); 15];
    for k in 0..3 {
        let b = V3::new(
            rng.uniform_in(-half, half),
            rng.uniform_in(-half, half),
            1.0,
        )
        .normalize();
        let o = V3::new(rng.normal(), rng.normal(), rng.normal());
        let depth = rng.uniform_in(0.1, 10.0);
        let world = |x_dev: V3| r.transpose() * (x_dev - t);
        v[k] = o;
        v[3 + k] = b;
        v[6 + k] = world(b * depth);
        v[9 + k] = world(o + b * depth);
        v[12 + k] = world(o * scale + b * depth);
    }
    v
}

fn write_file(path: &str, vectors: impl Iterator<Item = V3>) {
    let bytes: Vec<u8> = vectors
        .flat_map(|v| [v.x, v.y, v.z])
        .flat_map(f64::to_le_bytes)
        .collect();
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(&bytes))
        .unwrap();
}

fn write(dir: &str) {
    let mut rng = Rng::new(99);
    write_file(
        &format!("{dir}/p3p.bin"),
        (0..PROBLEMS).flat_map(|_| random_triple(&mut rng)),
    );
    let mut rng = Rng::new(1);
    write_file(
        &format!("{dir}/upright.bin"),
        (0..PROBLEMS).flat_map(|_| random_upright(&mut rng)),
    );
}

/// The problems of a file, `N` vectors each.
fn read<const N: usize>(path: &str) -> Vec<[V3; N]> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .unwrap();
    let values: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    values
        .chunks_exact(3 * N)
        .map(|p| std::array::from_fn(|k| V3::new(p[3 * k], p[3 * k + 1], p[3 * k + 2])))
        .collect()
}

/// Times `rounds` passes of `solve` (returning its number of solutions) over the problems.
fn report<P>(name: &str, problems: &[P], rounds: usize, solve: impl Fn(&P) -> usize) {
    if ONLY.get().is_some_and(|only| only != name) {
        return;
    }
    for _ in 0..rounds {
        let start = Instant::now();
        let found: usize = problems.iter().map(|p| solve(black_box(p))).sum();
        let per_call = start.elapsed().as_secs_f64() / problems.len() as f64;
        println!(
            "resect {name} {:.1} ns {:.4} solutions",
            per_call * 1e9,
            found as f64 / problems.len() as f64
        );
    }
}

fn time(dir: &str, rounds: usize) {
    let triples = read::<6>(&format!("{dir}/p3p.bin"));
    report("p3p", &triples, rounds, |t| {
        p3p(&[t[3], t[4], t[5]], &[t[0], t[1], t[2]]).len()
    });
    let upright = read::<15>(&format!("{dir}/upright.bin"));
    let up = V3::y();
    report("up2p", &upright, rounds, |u| {
        up2p(&[u[6], u[7]], &[u[3], u[4]], &up, &up).len()
    });
    report("ugp2p", &upright, rounds, |u| {
        ugp2p(&[u[9], u[10]], &[u[0], u[1]], &[u[3], u[4]], &up, &up).len()
    });
    report("ugp3ps", &upright, rounds, |u| {
        ugp3ps(
            &[u[12], u[13], u[14]],
            &[u[0], u[1], u[2]],
            &[u[3], u[4], u[5]],
            &up,
            &up,
        )
        .len()
    });
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("write") => write(&args[1]),
        Some("time") => {
            if let Some(only) = args.get(3) {
                ONLY.set(only.clone()).unwrap();
            }
            time(
                &args[1],
                args.get(2).and_then(|a| a.parse().ok()).unwrap_or(5),
            )
        }
        _ => eprintln!("usage: minimal_timing write DIR | time DIR [ROUNDS [SOLVER]]"),
    }
}
