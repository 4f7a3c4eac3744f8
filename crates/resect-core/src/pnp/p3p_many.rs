//! `Method::P3p` on any number of points: Lambda Twist P3P ([`crate::pnp::p3p`]; Persson & Nordberg, ECCV 2018)
//! on the widest triple and a few seeded random triples, every solution ranked by the angular cost over all points.

use crate::geometry::angular::bearing_cost;
use crate::geometry::shape::widest_triple;
use crate::pnp::p3p::p3p;
use crate::pose::{distinct_by, Pose};
use crate::rng::Rng;
use nalgebra::Vector3;

/// Extra random triples tried by [`p3p_many`] beside the widest one.
const EXTRA_TRIPLES: usize = 4;

/// `Method::P3p`: with exactly three points every P3P pose; with more, the poses of the widest triple (largest
/// triangle, found greedily) and of a few seeded random triples, ranked by the angular cost over all points
/// (best first, duplicates removed).
pub fn p3p_many(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    let n = points.len();
    if n != bearings.len() || n < 3 {
        return Vec::new();
    }
    let triple_poses = |t: [usize; 3]| {
        p3p(
            &[points[t[0]], points[t[1]], points[t[2]]],
            &[bearings[t[0]], bearings[t[1]], bearings[t[2]]],
        )
    };
    if n == 3 {
        return triple_poses([0, 1, 2]).into_iter().collect();
    }
    let mut triples: Vec<[usize; 3]> = widest_triple(points).into_iter().collect();
    let mut rng = Rng::new(0x9e37_79b9_7f4a_7c15 ^ n as u64);
    for _ in 0..EXTRA_TRIPLES {
        triples.push(rng.distinct_triple(n));
    }
    let mut ranked: Vec<(f64, Pose)> = triples
        .into_iter()
        .flat_map(triple_poses)
        .map(|p| (bearing_cost(&p, points, bearings), p))
        .filter(|(c, _)| c.is_finite())
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    distinct_by(ranked, 1e-9, |(_, p)| *p)
        .into_iter()
        .map(|(_, p)| p)
        .collect()
}
