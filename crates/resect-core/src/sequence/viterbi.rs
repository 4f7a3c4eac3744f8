//! The choice of one local minimum per frame for a whole sequence: the Viterbi algorithm (Viterbi, IEEE Trans.
//! Information Theory 13(2), 1967) over the frames' minima, second order so that the motion term can read a
//! change of velocity, with the min-sum forward-backward pass for every frame's best alternative.
//!
//! The cost of a labelling is `sum_k c_k / sigma^2` (each minimum's own fit) plus, for every three consecutive
//! frames, `0.5 e^T S^-1 e` with `e` the change of the mean angular velocity and velocity from one interval to the
//! next, and `S` its covariance: the process noise's `q^2 (dt_1 + dt_2) / 3` per axis and each minimum's own
//! covariance, propagated. A frame whose minima are all flat (its attitude poorly determined) weighs little.

use super::frames::Candidate;
use super::motion::ProcessNoise;
use crate::pose::rvec_from_matrix;
use nalgebra::{Matrix6, Vector6};

/// The chosen minimum of every frame and, per frame, how much more the best labelling with another minimum
/// there costs (infinite for a frame with one minimum).
#[derive(Debug, Clone, PartialEq)]
pub struct Labelling {
    /// The index of the chosen minimum per frame.
    pub labels: Vec<usize>,
    /// The cost gap per frame.
    pub gaps: Vec<f64>,
}

/// The motion cost of three consecutive minima.
fn motion_cost(
    (a, b, c): (&Candidate, &Candidate, &Candidate),
    (sa, sb, sc): (&Matrix6<f64>, &Matrix6<f64>, &Matrix6<f64>),
    (dt1, dt2): (f64, f64),
    noise: &ProcessNoise,
) -> f64 {
    let rate = |p: &Candidate, q: &Candidate, dt: f64| {
        let w = rvec_from_matrix(&(q.pose.rotation * p.pose.rotation.transpose())) / dt;
        let v = (q.pose.center() - p.pose.center()) / dt;
        Vector6::new(w.x, w.y, w.z, v.x, v.y, v.z)
    };
    let e = rate(b, c, dt2) - rate(a, b, dt1);
    let middle = 1.0 / dt1 + 1.0 / dt2;
    let mut s = sc / (dt2 * dt2) + sb * (middle * middle) + sa / (dt1 * dt1);
    let spread = (dt1 + dt2) / 3.0;
    for i in 0..3 {
        s[(i, i)] += noise.angular * noise.angular * spread;
        s[(i + 3, i + 3)] += noise.position * noise.position * spread;
    }
    match s.cholesky() {
        Some(ch) => 0.5 * e.dot(&ch.solve(&e)),
        None => f64::INFINITY,
    }
}

/// The labelling of least cost over the frames' candidates (each frame at least one), at times `times`.
pub fn label(
    candidates: &[&[Candidate]],
    times: &[f64],
    sigma: f64,
    noise: &ProcessNoise,
) -> Labelling {
    let n = candidates.len();
    let unary: Vec<Vec<f64>> = candidates
        .iter()
        .map(|f| f.iter().map(|c| c.cost / (sigma * sigma)).collect())
        .collect();
    let covs: Vec<Vec<Matrix6<f64>>> = candidates
        .iter()
        .map(|f| f.iter().map(|c| c.cofactor * (sigma * sigma)).collect())
        .collect();
    if n <= 2 {
        return independent(&unary);
    }
    // triple[k][(i, j, l)]: frames k - 1, k, k + 1, for k in 1..n - 1
    let triple = |k: usize, i: usize, j: usize, l: usize| {
        motion_cost(
            (
                &candidates[k - 1][i],
                &candidates[k][j],
                &candidates[k + 1][l],
            ),
            (&covs[k - 1][i], &covs[k][j], &covs[k + 1][l]),
            (times[k] - times[k - 1], times[k + 1] - times[k]),
            noise,
        )
    };
    let size = |k: usize| candidates[k].len();
    // forward[k][i][j]: the least cost of frames 0..=k with labels i at k - 1 and j at k (k >= 1)
    let mut forward: Vec<Vec<Vec<f64>>> = vec![Vec::new(); n];
    let mut back: Vec<Vec<Vec<usize>>> = vec![Vec::new(); n];
    forward[1] = (0..size(0))
        .map(|i| (0..size(1)).map(|j| unary[0][i] + unary[1][j]).collect())
        .collect();
    let mut costs: Vec<Vec<Vec<Vec<f64>>>> = vec![Vec::new(); n];
    for k in 1..n - 1 {
        // costs[k][i][j][l] of the triple (k - 1, k, k + 1), kept for the backward pass
        costs[k] = (0..size(k - 1))
            .map(|i| {
                (0..size(k))
                    .map(|j| (0..size(k + 1)).map(|l| triple(k, i, j, l)).collect())
                    .collect()
            })
            .collect();
        let mut f = vec![vec![f64::INFINITY; size(k + 1)]; size(k)];
        let mut b = vec![vec![0usize; size(k + 1)]; size(k)];
        for j in 0..size(k) {
            for l in 0..size(k + 1) {
                for i in 0..size(k - 1) {
                    let v = forward[k][i][j] + costs[k][i][j][l] + unary[k + 1][l];
                    if v < f[j][l] {
                        f[j][l] = v;
                        b[j][l] = i;
                    }
                }
            }
        }
        forward[k + 1] = f;
        back[k + 1] = b;
    }
    // backward[k][i][j]: the least cost of frames k + 1.. given labels i at k - 1 and j at k
    let mut backward: Vec<Vec<Vec<f64>>> = vec![Vec::new(); n];
    backward[n - 1] = vec![vec![0.0; size(n - 1)]; size(n - 2)];
    for k in (1..n - 1).rev() {
        backward[k] = (0..size(k - 1))
            .map(|i| {
                (0..size(k))
                    .map(|j| {
                        (0..size(k + 1))
                            .map(|l| costs[k][i][j][l] + unary[k + 1][l] + backward[k + 1][j][l])
                            .fold(f64::INFINITY, f64::min)
                    })
                    .collect()
            })
            .collect();
    }
    // the best labelling: the best last pair, then back
    let (mut best, mut bi, mut bj) = (f64::INFINITY, 0, 0);
    for i in 0..size(n - 2) {
        for j in 0..size(n - 1) {
            if forward[n - 1][i][j] < best {
                (best, bi, bj) = (forward[n - 1][i][j], i, j);
            }
        }
    }
    let mut labels = vec![0usize; n];
    (labels[n - 2], labels[n - 1]) = (bi, bj);
    for k in (2..n).rev() {
        labels[k - 2] = back[k][labels[k - 1]][labels[k]];
    }
    // the best total through each label of each frame: frame k's label is the second of the pair at k (k >= 1),
    // frame 0's the first of the pair at 1
    let through = |k: usize, i: usize, j: usize| forward[k][i][j] + backward[k][i][j];
    let gaps = (0..n)
        .map(|k| {
            let mut per_label = vec![f64::INFINITY; size(k)];
            let pair_at = k.max(1);
            for i in 0..size(pair_at - 1) {
                for j in 0..size(pair_at) {
                    let label = if k == 0 { i } else { j };
                    per_label[label] = per_label[label].min(through(pair_at, i, j));
                }
            }
            gap_of(&per_label, labels[k])
        })
        .collect();
    Labelling { labels, gaps }
}

/// Frames labelled alone (two frames or fewer: no change of velocity to read).
fn independent(unary: &[Vec<f64>]) -> Labelling {
    let labels: Vec<usize> = unary
        .iter()
        .map(|u| {
            (0..u.len())
                .min_by(|&a, &b| u[a].total_cmp(&u[b]))
                .unwrap_or(0)
        })
        .collect();
    let gaps = unary
        .iter()
        .zip(&labels)
        .map(|(u, &l)| gap_of(u, l))
        .collect();
    Labelling { labels, gaps }
}

/// How much more than the chosen label the best other one costs.
fn gap_of(per_label: &[f64], chosen: usize) -> f64 {
    let other = per_label
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != chosen)
        .map(|(_, v)| *v)
        .fold(f64::INFINITY, f64::min);
    other - per_label[chosen]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{matrix_from_rvec, Pose};
    use nalgebra::Vector3;

    fn candidate(angle: f64, x: f64, cost: f64) -> Candidate {
        let r = matrix_from_rvec(&Vector3::new(angle, 0.0, 0.0));
        Candidate {
            pose: Pose::new(r, -r * Vector3::new(x, 0.0, -5.0)),
            cost,
            normal: Matrix6::identity() * 1e4,
            cofactor: Matrix6::identity() * 1e-4,
        }
    }

    #[test]
    fn the_labelling_follows_the_motion_through_frames_whose_wrong_minimum_fits_better() {
        // the true motion turns 0.01 rad per frame; every frame has a mirror minimum at -angle, and in frames
        // 3 and 4 the mirror fits a little better
        let noise = ProcessNoise {
            angular: 0.001,
            position: 0.001,
        };
        let frames: Vec<Vec<Candidate>> = (0..8)
            .map(|k| {
                let a = 0.2 + 0.01 * k as f64;
                let (true_cost, mirror_cost) = if k == 3 || k == 4 {
                    (1.0, 0.5)
                } else {
                    (0.5, 1.0)
                };
                vec![
                    candidate(-a, 0.0, mirror_cost),
                    candidate(a, 0.0, true_cost),
                ]
            })
            .collect();
        let times: Vec<f64> = (0..8).map(|k| k as f64).collect();
        let frames: Vec<&[Candidate]> = frames.iter().map(Vec::as_slice).collect();
        let found = label(&frames, &times, 1.0, &noise);
        assert_eq!(found.labels, vec![1; 8]);
        assert!(found.gaps.iter().all(|g| *g > 1.0), "{:?}", found.gaps);
        // alone, frames 3 and 4 would take the mirror
        let alone = label(&frames[3..5], &times[3..5], 1.0, &noise);
        assert_eq!(alone.labels, vec![0, 0]);
    }
}
