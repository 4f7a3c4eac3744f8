//! The time of Lambda Twist P3P on random noise-free triples, on problems shared with a peer through a file:
//! `cargo run --release --example p3p_timing -- write FILE` writes 100,000 triples (a random camera, three points
//! uniform in the box `|x|, |y| <= 2`, `1 <= z <= 6` in front of it);
//! `cargo run --release --example p3p_timing -- time FILE [ROUNDS]` prints the CPU time per call of each round
//! (from `/proc/thread-self/schedstat` on Linux, wall time elsewhere) and the mean number of solutions.
//!
//! File layout (little-endian `f64`): per triple the three unit bearings, then the three world points.

use nalgebra::Vector3;
use resect_core::pnp::p3p::p3p;
use resect_core::pose::Pose;
use resect_core::rng::Rng;
use std::io::{Read, Write};
use std::time::Instant;

const TRIPLES: usize = 100_000;

type Triple = ([Vector3<f64>; 3], [Vector3<f64>; 3]);

fn random_triple(rng: &mut Rng) -> Triple {
    let center = Vector3::new(
        rng.uniform_in(-10.0, 10.0),
        rng.uniform_in(-10.0, 10.0),
        rng.uniform_in(-10.0, 10.0),
    );
    let pose = Pose::from_center(rng.rotation(), center);
    let inv = pose.inverse();
    let cam: [Vector3<f64>; 3] = std::array::from_fn(|_| {
        Vector3::new(
            rng.uniform_in(-2.0, 2.0),
            rng.uniform_in(-2.0, 2.0),
            rng.uniform_in(1.0, 6.0),
        )
    });
    (cam.map(|p| p.normalize()), cam.map(|p| inv.transform(&p)))
}

fn write(path: &str) {
    let mut rng = Rng::new(99);
    let mut out = Vec::with_capacity(TRIPLES * 18 * 8);
    for _ in 0..TRIPLES {
        let (b, w) = random_triple(&mut rng);
        for v in b.iter().chain(&w) {
            v.iter()
                .for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
        }
    }
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(&out))
        .unwrap();
}

fn read(path: &str) -> Vec<Triple> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .unwrap();
    let values: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    values
        .chunks_exact(18)
        .map(|t| {
            let v = |k: usize| Vector3::new(t[3 * k], t[3 * k + 1], t[3 * k + 2]);
            ([v(0), v(1), v(2)], [v(3), v(4), v(5)])
        })
        .collect()
}

/// The CPU time of this thread (seconds), or the wall time since the first call where it is not available.
fn cpu_seconds() -> f64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or_else(
            || START.get_or_init(Instant::now).elapsed().as_secs_f64(),
            |ns| ns * 1e-9,
        )
}

fn time(path: &str, rounds: usize) {
    let triples = read(path);
    for _ in 0..rounds {
        let start = cpu_seconds();
        let mut found = 0usize;
        for (b, w) in &triples {
            found +=
                std::hint::black_box(p3p(std::hint::black_box(w), std::hint::black_box(b))).len();
        }
        let per_call = (cpu_seconds() - start) / triples.len() as f64;
        println!(
            "p3p {:.1} ns per call, {:.4} solutions per call",
            per_call * 1e9,
            found as f64 / triples.len() as f64
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("write") => write(&args[1]),
        Some("time") => time(
            &args[1],
            args.get(2).and_then(|a| a.parse().ok()).unwrap_or(5),
        ),
        _ => eprintln!("usage: p3p_timing write FILE | time FILE [ROUNDS]"),
    }
}
