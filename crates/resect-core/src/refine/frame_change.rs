//! Normal matrices between the normalized frame of a problem and its original frame.

use nalgebra::{Matrix3, Matrix6, Vector3};

/// `J^T J` of the normalized scene's parametrization `(w, t')` in the original one `(w, t)`: the same pose
/// perturbed has `t' = s (t + R c)`, so `dt' = s (dt - [R c]x w)` and `J = J' T` with
/// `T = [[I, 0], [-s [R c]x, s I]]`.
pub(crate) fn normal_to_original(
    normal: &Matrix6<f64>,
    rotation: &Matrix3<f64>,
    centroid: &Vector3<f64>,
    scale: f64,
) -> Matrix6<f64> {
    // by 3 x 3 blocks, N = [[A, B], [B^T, C]] and K = -s [R c]x: T^T N T =
    // [[A + B K + (B K)^T + K^T C K, s (B + K^T C)], [s (B + K^T C)^T, s^2 C]]
    let k = -(rotation * centroid).cross_matrix() * scale;
    let a = normal.fixed_view::<3, 3>(0, 0).into_owned();
    let b = normal.fixed_view::<3, 3>(0, 3).into_owned();
    let c = normal.fixed_view::<3, 3>(3, 3).into_owned();
    let (bk, ck) = (b * k, c * k);
    let top_left = a + bk + bk.transpose() + k.transpose() * ck;
    let top_right = (b + ck.transpose()) * scale;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&top_left);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&top_right);
    out.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&top_right.transpose());
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(c * (scale * scale)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::matrix_from_rvec;
    use crate::rng::Rng;

    #[test]
    fn the_blockwise_change_of_frame_is_the_full_product() {
        let mut rng = Rng::new(12);
        let m = Matrix6::from_fn(|_, _| rng.uniform_in(-1.0, 1.0));
        let normal = m * m.transpose();
        let rotation = matrix_from_rvec(&Vector3::new(0.3, -1.2, 0.7));
        let centroid = Vector3::new(1e3, -2e3, 5e2);
        let scale = 0.013;
        let k = -(rotation * centroid).cross_matrix() * scale;
        let mut t = Matrix6::identity();
        t.fixed_view_mut::<3, 3>(3, 0).copy_from(&k);
        t.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * scale));
        let full = t.transpose() * normal * t;
        let blocks = normal_to_original(&normal, &rotation, &centroid, scale);
        assert!(
            (blocks - full).norm() <= 1e-13 * full.norm(),
            "{}",
            (blocks - full).norm()
        );
    }
}
