//! The least-squares ground plane through footholds: the slope the controller tilts the body
//! by and the plane the blind X-Gait planner puts its steps on (paper section 6: on the slope
//! "the ground plane is estimated from the feet").

use nalgebra::{Matrix3, Vector2, Vector3};

/// The plane `z = height + slope . (xy - centre)` through `points`, world: its centre (the
/// points' mean) and slope `(dz/dx, dz/dy)`; `None` when the points do not span a plane
/// (collinear, or fewer than three).
pub fn fit_plane(points: &[Vector3<f64>]) -> Option<(Vector3<f64>, Vector2<f64>)> {
    if points.len() < 3 {
        return None;
    }
    // Centred coordinates: the height drops out of the normal equations.
    let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for p in points {
        let d = p - mean;
        let row = Vector3::new(d.x, d.y, 1.0);
        a += row * row.transpose();
        b += row * d.z;
    }
    // The plane's horizontal extent must be at least a few centimetres both ways (NaN fails).
    let det = a.determinant().abs();
    if det.is_nan() || det < 1e-6 {
        return None;
    }
    let s = a.try_inverse()? * b;
    Some((mean, Vector2::new(s.x, s.y)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ramps_feet_give_its_slope_and_a_line_gives_none() {
        let feet: Vec<_> = [(0.5, 0.3), (0.5, -0.3), (-0.5, 0.3), (-0.5, -0.3)].iter().map(|&(x, y)| Vector3::new(x, y, 0.2 + 0.14 * x - 0.05 * y)).collect();
        let (centre, slope) = fit_plane(&feet).expect("a plane");
        assert!((slope - Vector2::new(0.14, -0.05)).norm() < 1e-12 && (centre.z - 0.2).abs() < 1e-12);
        let line: Vec<_> = (0..4).map(|k| Vector3::new(k as f64, 0.0, 0.0)).collect();
        assert_eq!(fit_plane(&line), None);
        assert_eq!(fit_plane(&feet[..2]), None);
        assert_eq!(fit_plane(&[Vector3::new(f64::NAN, 0.0, 0.0), feet[1], feet[2]]), None);
    }
}
