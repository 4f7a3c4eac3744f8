//! Tangent frames of unit vectors.

use nalgebra::{Matrix3, Vector3};

/// Two unit vectors that complete the unit vector `b` to a right-handed orthonormal frame `(u1, u2, b)`.
pub fn tangent_basis(b: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = b.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vector3::x()
    } else if a.y <= a.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let u1 = axis.cross(b).normalize();
    let u2 = b.cross(&u1);
    (u1, u2)
}

/// A rotation taking the unit vector `a` onto +z (rows `u1, u2, a` of its tangent frame).
pub fn rotation_to_z(a: &Vector3<f64>) -> Matrix3<f64> {
    let (u1, u2) = tangent_basis(a);
    Matrix3::from_rows(&[u1.transpose(), u2.transpose(), a.transpose()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn tangent_basis_is_orthonormal_and_right_handed() {
        let mut rng = Rng::new(3);
        for _ in 0..100 {
            let b = rng.unit_vector();
            let (u1, u2) = tangent_basis(&b);
            let m = Matrix3::from_columns(&[u1, u2, b]);
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-14);
            assert!((m.determinant() - 1.0).abs() < 1e-14);
            assert!((rotation_to_z(&b) * b - Vector3::z()).norm() < 1e-14);
        }
    }
}
