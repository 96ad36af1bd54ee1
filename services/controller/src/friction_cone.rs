//! Friction-cone basis vectors: the polyhedral inscription of the Coulomb cone of paper
//! section 5.2, eq 23 (`f_c = beta_c rho_c`).
//!
//! Owns the construction of the `m` unit basis vectors of one contact point. Each vector lies on
//! the cone's surface (it is an edge of the inscribed pyramid), so every non-negative
//! combination `beta rho`, `rho >= 0`, is inside the true cone: the QP needs only bounds on
//! `rho`, never a second-order constraint. The price is conservatism between the edges: with 4
//! vectors the largest tangential force in a direction half-way between two edges is
//! `mu / sqrt(2)` times the normal force.

use nalgebra::Vector3;

/// Writes the `basis.len()` unit basis vectors of the friction pyramid inscribed in the cone of
/// friction coefficient `mu` about `normal_world` (3, world frame, need not be unit length).
///
/// Vector `k` points along `normal + mu (cos(theta_k) t1 + sin(theta_k) t2)`, normalised, with
/// `theta_k = 2 pi k / m` and `(t1, t2)` a tangent basis: `t1` is world x projected onto the
/// tangent plane (world y if the normal is along x), so on flat ground the edges point along
/// +x, +y, -x, -y.
///
/// Returns `false` and leaves `basis` unchanged if the normal is zero or not finite, or `mu` is
/// negative or not finite.
pub fn friction_pyramid_basis(normal_world: &Vector3<f64>, mu: f64, basis: &mut [Vector3<f64>]) -> bool {
    let n_norm = normal_world.norm();
    if !(n_norm.is_finite() && n_norm > 0.0 && mu.is_finite() && mu >= 0.0) {
        return false;
    }
    let n = normal_world / n_norm;
    // Project world x onto the tangent plane; fall back to world y when the normal is near x.
    let seed = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let t1 = (seed - n * n.dot(&seed)).normalize();
    let t2 = n.cross(&t1);
    let m = basis.len() as f64;
    for (k, b) in basis.iter_mut().enumerate() {
        let theta = 2.0 * std::f64::consts::PI * k as f64 / m;
        *b = (n + (t1 * theta.cos() + t2 * theta.sin()) * mu).normalize();
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_basis_vector_lies_on_the_cone_surface() {
        let normal = Vector3::new(0.1, -0.2, 1.0);
        let mut basis = [Vector3::zeros(); 4];
        assert!(friction_pyramid_basis(&normal, 0.7, &mut basis));
        let n = normal.normalize();
        for b in &basis {
            assert!((b.norm() - 1.0).abs() < 1e-12);
            let normal_part = b.dot(&n);
            let tangential = (b - n * normal_part).norm();
            assert!((tangential / normal_part - 0.7).abs() < 1e-12, "edge on the cone: |f_t| = mu f_n");
        }
    }

    #[test]
    fn flat_ground_edges_point_along_the_world_axes() {
        let mut basis = [Vector3::zeros(); 4];
        assert!(friction_pyramid_basis(&Vector3::z(), 1.0, &mut basis));
        let s = 1.0 / 2f64.sqrt();
        let expected = [Vector3::new(s, 0.0, s), Vector3::new(0.0, s, s), Vector3::new(-s, 0.0, s), Vector3::new(0.0, -s, s)];
        for (b, e) in basis.iter().zip(&expected) {
            assert!((b - e).norm() < 1e-12, "{b:?} vs {e:?}");
        }
    }

    #[test]
    fn a_zero_normal_or_negative_friction_is_refused() {
        let mut basis = [Vector3::zeros(); 4];
        assert!(!friction_pyramid_basis(&Vector3::zeros(), 0.7, &mut basis));
        assert!(!friction_pyramid_basis(&Vector3::z(), -0.1, &mut basis));
        assert!(!friction_pyramid_basis(&Vector3::z(), f64::NAN, &mut basis));
        assert!(basis.iter().all(|b| *b == Vector3::zeros()));
    }
}
