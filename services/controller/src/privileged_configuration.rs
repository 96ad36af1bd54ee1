//! The privileged-configuration task of paper section 5.2: a joint-space PD towards a nominal
//! posture (eq 25) projected into the null space of the other motion tasks with a damped
//! pseudo-inverse (eq 26), `qdd_p* = (I - J# J) qdd_p`.
//!
//! Owns the PD law and the damped null-space projector `N = I - J^T (J J^T + lambda^2 I)^-1 J`.
//! It does not choose which tasks make up `J` (the QP does) and solves nothing else. Buffers are
//! sized by [`NullSpaceProjector::new`], so [`NullSpaceProjector::project`] allocates nothing.
//!
//! Why damped: the undamped projector is discontinuous at a singularity (the rank of `J` drops
//! and `N` jumps from zero to a rank-one projector). With damping, the directions `J` barely
//! moves (singular value `sigma`) pass a fraction `lambda^2 / (sigma^2 + lambda^2)` of the
//! privileged acceleration, which is what lets it pull a leg out of the abduction-aligned
//! singularity the paper describes.

use nalgebra::DMatrix;

/// Eq 25: `qdd_p = kp (q_p - q) + kd (qd_p - qd)`, element by element. All slices have the
/// same length (the joints, n); `out` receives the desired joint accelerations, rad/s^2.
pub fn privileged_acceleration(kp: f64, kd: f64, q_p: &[f64], q: &[f64], qd_p: &[f64], qd: &[f64], out: &mut [f64]) {
    for (k, o) in out.iter_mut().enumerate() {
        *o = kp * (q_p[k] - q[k]) + kd * (qd_p[k] - qd[k]);
    }
}

/// Damped least-squares null-space projector for a `rows x cols` Jacobian (eq 26).
#[derive(Debug, Clone)]
pub struct NullSpaceProjector {
    gram: DMatrix<f64>,
    solved: DMatrix<f64>,
}

/// Why [`NullSpaceProjector::project`] refused its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NullSpaceProjectError {
    /// `J` or the output does not have the shape the projector was sized for.
    #[error("null-space projector sized for a {rows}x{cols} Jacobian got J {j_rows}x{j_cols} and output {out_rows}x{out_cols}")]
    WrongShape {
        /// Rows the projector was sized for.
        rows: usize,
        /// Columns the projector was sized for.
        cols: usize,
        /// Rows of J given.
        j_rows: usize,
        /// Columns of J given.
        j_cols: usize,
        /// Rows of the output given.
        out_rows: usize,
        /// Columns of the output given.
        out_cols: usize,
    },
    /// `J J^T + lambda^2 I` is not positive definite: the damping is zero on a rank-deficient
    /// `J`, or `J` holds a NaN.
    #[error("J J^T + damping^2 I is not positive definite (zero damping on a singular J, or a NaN in J)")]
    NotPositiveDefinite,
}

impl NullSpaceProjector {
    /// Sizes the buffers for a `rows x cols` Jacobian. The only allocating call.
    pub fn new(rows: usize, cols: usize) -> Self {
        Self { gram: DMatrix::zeros(rows, rows), solved: DMatrix::zeros(rows, cols) }
    }

    /// Writes `N = I - J^T (J J^T + damping^2 I)^-1 J` (cols x cols) into `out`. `j` is the
    /// stacked task Jacobian (rows x cols, any consistent frame: the rows should carry comparable
    /// units, since the damping is one number for all of them). Allocates nothing.
    pub fn project(&mut self, j: &DMatrix<f64>, damping: f64, out: &mut DMatrix<f64>) -> Result<(), NullSpaceProjectError> {
        let (rows, cols) = self.solved.shape();
        if j.shape() != (rows, cols) || out.shape() != (cols, cols) {
            return Err(NullSpaceProjectError::WrongShape {
                rows,
                cols,
                j_rows: j.nrows(),
                j_cols: j.ncols(),
                out_rows: out.nrows(),
                out_cols: out.ncols(),
            });
        }
        // J J^T by hand: `j.transpose()` would allocate a copy.
        for a in 0..rows {
            for b in 0..=a {
                let mut s = 0.0;
                for c in 0..cols {
                    s += j[(a, c)] * j[(b, c)];
                }
                if a == b {
                    s += damping * damping;
                }
                self.gram[(a, b)] = s;
                self.gram[(b, a)] = s;
            }
        }
        cholesky_in_place(&mut self.gram)?;
        self.solved.copy_from(j);
        cholesky_solve_columns(&self.gram, &mut self.solved);
        // N = I - J^T X with X = (J J^T + lambda^2 I)^-1 J.
        out.gemm_tr(-1.0, j, &self.solved, 0.0);
        for d in 0..cols {
            out[(d, d)] += 1.0;
        }
        Ok(())
    }
}

/// Lower Cholesky factor of the symmetric positive-definite `a`, written over its lower triangle.
fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), NullSpaceProjectError> {
    let n = a.nrows();
    for c in 0..n {
        let mut d = a[(c, c)];
        for k in 0..c {
            d -= a[(c, k)] * a[(c, k)];
        }
        // Also catches a NaN, which fails every comparison.
        if d.is_nan() || d <= 0.0 {
            return Err(NullSpaceProjectError::NotPositiveDefinite);
        }
        let d = d.sqrt();
        a[(c, c)] = d;
        for r in c + 1..n {
            let mut s = a[(r, c)];
            for k in 0..c {
                s -= a[(r, k)] * a[(c, k)];
            }
            a[(r, c)] = s / d;
        }
    }
    Ok(())
}

/// Solves `L L^T X = B` for every column of `b`, in place; `l` holds the factor from
/// [`cholesky_in_place`] in its lower triangle.
fn cholesky_solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = l.nrows();
    for col in 0..b.ncols() {
        for r in 0..n {
            let mut s = b[(r, col)];
            for k in 0..r {
                s -= l[(r, k)] * b[(k, col)];
            }
            b[(r, col)] = s / l[(r, r)];
        }
        for r in (0..n).rev() {
            let mut s = b[(r, col)];
            for k in r + 1..n {
                s -= l[(k, r)] * b[(k, col)];
            }
            b[(r, col)] = s / l[(r, r)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pd_law_pulls_towards_the_privileged_posture_and_damps_velocity() {
        let mut out = [0.0; 2];
        privileged_acceleration(40.0, 6.0, &[0.5, 0.0], &[0.4, 0.0], &[0.0, 0.0], &[0.0, 1.0], &mut out);
        assert!((out[0] - 4.0).abs() < 1e-12);
        assert!((out[1] + 6.0).abs() < 1e-12);
    }

    #[test]
    fn a_zero_jacobian_leaves_the_whole_space_free() {
        let mut p = NullSpaceProjector::new(2, 3);
        let mut n = DMatrix::zeros(3, 3);
        p.project(&DMatrix::zeros(2, 3), 0.01, &mut n).unwrap();
        assert!((n - DMatrix::<f64>::identity(3, 3)).norm() < 1e-12);
    }

    #[test]
    fn the_projector_annihilates_the_row_space_up_to_the_damping() {
        // Rank 2 in a 4-dimensional space: N must kill both rows (to O(lambda^2)) and keep the
        // complement exactly.
        let j = DMatrix::from_row_slice(2, 4, &[1.0, 2.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0]);
        let mut p = NullSpaceProjector::new(2, 4);
        let mut n = DMatrix::zeros(4, 4);
        p.project(&j, 1e-4, &mut n).unwrap();
        assert!((&j * &n).norm() < 1e-6, "J N = {}", (&j * &n).norm());
        let free = nalgebra::DVector::from_row_slice(&[0.0, 0.0, 0.0, 1.0]);
        assert!((&n * &free - &free).norm() < 1e-12);
    }

    #[test]
    fn damping_passes_a_fraction_of_a_nearly_singular_direction() {
        // One row of tiny norm sigma = 1e-3 with lambda = 1e-2: N keeps about
        // lambda^2 / (sigma^2 + lambda^2) = 0.99 of that direction.
        let j = DMatrix::from_row_slice(1, 2, &[1e-3, 0.0]);
        let mut p = NullSpaceProjector::new(1, 2);
        let mut n = DMatrix::zeros(2, 2);
        p.project(&j, 1e-2, &mut n).unwrap();
        assert!((n[(0, 0)] - 1e-4 / (1e-6 + 1e-4)).abs() < 1e-12);
    }

    #[test]
    fn zero_damping_on_a_singular_jacobian_is_reported() {
        let j = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 0.0]);
        let mut p = NullSpaceProjector::new(2, 2);
        let mut n = DMatrix::zeros(2, 2);
        assert_eq!(p.project(&j, 0.0, &mut n), Err(NullSpaceProjectError::NotPositiveDefinite));
        assert!(matches!(p.project(&DMatrix::zeros(3, 2), 0.1, &mut n), Err(NullSpaceProjectError::WrongShape { .. })));
    }
}
