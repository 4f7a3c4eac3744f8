//! Timing of the minimal solvers built on the intersection of three quadrics (E3Q3): `gp3p`, `gp4ps`, `p4pf`,
//! `p3ll`, `p2p1ll` and `p1p2ll` on 20,000 random instances each, with the share of instances whose true pose is
//! among the solutions to 1e-9.
//!
//! `cargo run --release --example e3q3_timing -- SOLVER ROUNDS [PATH]`: CPU time of the calling thread per call
//! (from `/proc/thread-self/schedstat`, which may count in scheduler ticks: use enough rounds; wall time where
//! it cannot be read). With `PATH` the instances are also
//! written there, little-endian `f64`s one instance after another (the inputs in the argument order of the
//! solver, then the true rotation row-major and translation, then the scale or focal length where there is one),
//! for a comparison program to read the same instances.

use nalgebra::{Matrix3, Vector2, Vector3};
use resect_core::gpnp::{gp3p::gp3p, gp4ps::gp4ps};
use resect_core::pnp::{p1p2ll::p1p2ll, p2p1ll::p2p1ll, p3ll::p3ll, p4pf::p4pf};
use resect_core::pose::Pose;
use resect_core::rng::Rng;
use std::hint::black_box;
use std::io::Write;
use std::time::Instant;

type V3 = Vector3<f64>;
type V2 = Vector2<f64>;

const INSTANCES: usize = 20_000;
/// Half the field of view of the central and generalized rays (radians): 35 degrees.
const HALF_FOV: f64 = 0.610_865_238_198_015_3;

/// The inputs of one solver's instance and its truth (scale or focal length in `extra`, 1 otherwise).
enum Input {
    Gp3p([V3; 3], [V3; 3], [V3; 3]),
    Gp4ps([V3; 4], [V3; 4], [V3; 4]),
    P4pf([V3; 4], [V2; 4]),
    P3ll([V3; 3], [V3; 3], [V3; 3]),
    P2p1ll([V3; 2], [V3; 2], V3, V3, V3),
    P1p2ll(V3, V3, [V3; 2], [V3; 2], [V3; 2]),
}

struct Instance {
    input: Input,
    truth: Pose,
    extra: f64,
}

/// A ray direction within the field of view, unit length.
fn view_direction(rng: &mut Rng) -> V3 {
    let h = HALF_FOV.tan();
    V3::new(
        h * rng.uniform_in(-1.0, 1.0),
        h * rng.uniform_in(-1.0, 1.0),
        1.0,
    )
    .normalize()
}

/// A point in front of the camera (as in the solvers' tests).
fn in_front(rng: &mut Rng) -> V3 {
    V3::new(
        rng.uniform_in(-1.0, 1.0),
        rng.uniform_in(-1.0, 1.0),
        rng.uniform_in(2.0, 10.0),
    )
}

/// A world line through a point in front of the camera: the image line's normal, the world point and direction.
fn line(rng: &mut Rng, inv: &Pose) -> (V3, V3, V3) {
    let (c, v) = (in_front(rng), rng.unit_vector());
    (c.cross(&v).normalize(), inv.transform(&c), inv.rotation * v)
}

fn instance(solver: &str, rng: &mut Rng) -> Instance {
    let rotation = rng.rotation();
    match solver {
        "gp3p" | "gp4ps" | "p4pf" => {
            let t = V3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
            );
            // The device sees `scale R X + t = origin + mu direction`; p4pf's origins are the centre.
            let scale = if solver == "gp4ps" {
                1.0 / rng.uniform_in(0.1, 10.0)
            } else {
                1.0
            };
            let focal = rng.uniform_in(100.0, 1000.0);
            let mut x = [V3::zeros(); 4];
            let mut o = [V3::zeros(); 4];
            let mut d = [V3::zeros(); 4];
            for i in 0..4 {
                if solver != "p4pf" {
                    o[i] = V3::new(rng.normal(), rng.normal(), rng.normal()) * scale;
                }
                d[i] = view_direction(rng);
                let depth = rng.uniform_in(0.1, 10.0) * scale;
                x[i] = rotation.transpose() * (o[i] + d[i] * depth - t) / scale;
            }
            let truth = Pose::new(rotation, t);
            let input = match solver {
                "gp3p" => Input::Gp3p([x[0], x[1], x[2]], [o[0], o[1], o[2]], [d[0], d[1], d[2]]),
                "gp4ps" => Input::Gp4ps(x, o, d),
                _ => Input::P4pf(x, d.map(|v| V2::new(v.x / v.z, v.y / v.z) * focal)),
            };
            let extra = match solver {
                "gp4ps" => scale,
                "p4pf" => focal,
                _ => 1.0,
            };
            Instance {
                input,
                truth,
                extra,
            }
        }
        _ => {
            let truth = Pose::new(rotation, V3::new(rng.normal(), rng.normal(), rng.normal()));
            let inv = truth.inverse();
            let point = |rng: &mut Rng| {
                let c = in_front(rng);
                (c.normalize(), inv.transform(&c))
            };
            let input = match solver {
                "p3ll" => {
                    let l = [line(rng, &inv), line(rng, &inv), line(rng, &inv)];
                    Input::P3ll(l.map(|l| l.0), l.map(|l| l.1), l.map(|l| l.2))
                }
                "p2p1ll" => {
                    let (a, b) = (point(rng), point(rng));
                    let (l, lx, lv) = line(rng, &inv);
                    Input::P2p1ll([a.0, b.0], [a.1, b.1], l, lx, lv)
                }
                "p1p2ll" => {
                    let (x, xw) = point(rng);
                    let l = [line(rng, &inv), line(rng, &inv)];
                    Input::P1p2ll(x, xw, l.map(|l| l.0), l.map(|l| l.1), l.map(|l| l.2))
                }
                other => panic!("unknown solver {other}"),
            };
            Instance {
                input,
                truth,
                extra: 1.0,
            }
        }
    }
}

/// The solutions' poses (for the truth test) of one call.
fn solve(input: &Input) -> Vec<Pose> {
    match input {
        Input::Gp3p(x, o, d) => gp3p(x, o, d),
        Input::Gp4ps(x, o, d) => gp4ps(x, o, d).into_iter().map(|s| s.pose).collect(),
        Input::P4pf(x, u) => p4pf(x, u).into_iter().map(|s| s.pose).collect(),
        Input::P3ll(l, x, v) => p3ll(l, x, v),
        Input::P2p1ll(b, x, l, lx, lv) => p2p1ll(b, x, l, lx, lv),
        Input::P1p2ll(b, x, l, lx, lv) => p1p2ll(b, x, l, lx, lv),
    }
}

/// The number of solutions of one call, as timed.
fn count(input: &Input) -> usize {
    match input {
        Input::Gp3p(x, o, d) => gp3p(x, o, d).len(),
        Input::Gp4ps(x, o, d) => gp4ps(x, o, d).len(),
        Input::P4pf(x, u) => p4pf(x, u).len(),
        Input::P3ll(l, x, v) => p3ll(l, x, v).len(),
        Input::P2p1ll(b, x, l, lx, lv) => p2p1ll(b, x, l, lx, lv).len(),
        Input::P1p2ll(b, x, l, lx, lv) => p1p2ll(b, x, l, lx, lv).len(),
    }
}

/// The true pose to 1e-9: rotation entries within 1e-9, translation within 1e-9 (1 + |t|).
fn matches(a: &Pose, truth: &Pose) -> bool {
    (a.rotation - truth.rotation).amax() <= 1e-9
        && (a.translation - truth.translation).amax() <= 1e-9 * (1.0 + truth.translation.norm())
}

fn flatten(inst: &Instance) -> Vec<f64> {
    let mut out = Vec::new();
    let mut put = |v: &V3| out.extend_from_slice(v.as_slice());
    match &inst.input {
        Input::Gp3p(x, o, d) => (0..3).for_each(|i| [x[i], o[i], d[i]].iter().for_each(&mut put)),
        Input::Gp4ps(x, o, d) => (0..4).for_each(|i| [x[i], o[i], d[i]].iter().for_each(&mut put)),
        Input::P4pf(x, u) => {
            (0..4).for_each(|i| put(&V3::new(u[i].x, u[i].y, 0.0)));
            x.iter().for_each(&mut put);
        }
        Input::P3ll(l, x, v) => [l, x, v].iter().for_each(|a| a.iter().for_each(&mut put)),
        Input::P2p1ll(b, x, l, lx, lv) => b.iter().chain(x).chain([l, lx, lv]).for_each(&mut put),
        Input::P1p2ll(b, x, l, lx, lv) => [b, x]
            .into_iter()
            .chain(l)
            .chain(lx)
            .chain(lv)
            .for_each(&mut put),
    }
    let r: Matrix3<f64> = inst.truth.rotation;
    out.extend((0..9).map(|k| r[(k / 3, k % 3)]));
    out.extend_from_slice(inst.truth.translation.as_slice());
    out.push(inst.extra);
    out
}

/// Nanoseconds of CPU time of the calling thread, or of wall time where the kernel does not say.
fn thread_time_ns(wall: &Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .unwrap_or_else(|| wall.elapsed().as_secs_f64() * 1e9)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let solver = args.get(1).map_or("p3ll", String::as_str);
    let rounds: usize = args.get(2).map_or(10, |r| r.parse().expect("ROUNDS"));
    let mut rng = Rng::new(2026);
    let instances: Vec<Instance> = (0..INSTANCES).map(|_| instance(solver, &mut rng)).collect();
    if let Some(path) = args.get(3) {
        let mut file = std::io::BufWriter::new(std::fs::File::create(path).expect("PATH"));
        for inst in &instances {
            for v in flatten(inst) {
                file.write_all(&v.to_le_bytes()).unwrap();
            }
        }
    }
    let found = instances
        .iter()
        .filter(|i| solve(&i.input).iter().any(|p| matches(p, &i.truth)))
        .count();
    let wall = Instant::now();
    let start = thread_time_ns(&wall);
    let mut total = 0;
    for _ in 0..rounds {
        for inst in &instances {
            total += count(black_box(&inst.input));
        }
    }
    let ns = thread_time_ns(&wall) - start;
    let calls = (rounds * INSTANCES).max(1) as f64;
    println!(
        "{solver} {:.3} us/call (thread CPU), {:.3} solutions/call, truth to 1e-9 in {found} of {INSTANCES}",
        ns / calls / 1e3,
        total as f64 / calls,
    );
}
