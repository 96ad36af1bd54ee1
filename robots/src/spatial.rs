//! Spatial algebra: rigid transforms, spatial motions, spatial forces and rigid-body inertias.
//!
//! Owns the small fixed-size types every algorithm is written in. Layouts follow Pinocchio:
//! a motion is `[linear; angular]`, a force is `[force; torque]`, both expressed in some frame
//! at that frame's origin. Everything here is `Copy` and stack-allocated, so algorithms built
//! on it allocate nothing. It must not know about models, URDF or joints.

use nalgebra::{Matrix3, Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};

/// Skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A rigid transform `a_X_b`: the placement of frame b expressed in frame a.
///
/// A point with coordinates `p_b` in b has coordinates `rotation * p_b + translation` in a.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// Orientation of b in a (columns are b's axes in a's coordinates).
    pub rotation: Matrix3<f64>,
    /// Position of b's origin in a, metres.
    pub translation: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity transform.
    pub fn identity() -> Self {
        Self { rotation: Matrix3::identity(), translation: Vector3::zeros() }
    }

    /// A transform from a rotation matrix and a translation.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self { rotation, translation }
    }

    /// A transform from URDF `xyz` (metres) and `rpy` (radians, fixed axes: R = Rz(y) Ry(p) Rx(r)).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        Self { rotation: *r.matrix(), translation: Vector3::new(xyz[0], xyz[1], xyz[2]) }
    }

    /// A transform from a unit quaternion and a translation.
    pub fn from_quaternion(q: &UnitQuaternion<f64>, translation: Vector3<f64>) -> Self {
        Self { rotation: *q.to_rotation_matrix().matrix(), translation }
    }

    /// Composition `a_X_c = a_X_b * b_X_c`.
    #[inline]
    pub fn compose(&self, b_x_c: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * b_x_c.rotation,
            translation: self.rotation * b_x_c.translation + self.translation,
        }
    }

    /// The inverse transform `b_X_a`.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 { rotation: rt, translation: -(rt * self.translation) }
    }

    /// Maps a point from b to a.
    #[inline]
    pub fn act_point(&self, p_b: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p_b + self.translation
    }

    /// Maps a motion expressed in b to the same motion expressed in a.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let angular = self.rotation * m.angular;
        Motion { linear: self.rotation * m.linear + self.translation.cross(&angular), angular }
    }

    /// Maps a motion expressed in a to the same motion expressed in b.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let rt = self.rotation.transpose();
        Motion {
            linear: rt * (m.linear - self.translation.cross(&m.angular)),
            angular: rt * m.angular,
        }
    }

    /// Maps a force expressed in b to the same force expressed in a.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let linear = self.rotation * f.linear;
        Force { linear, angular: self.rotation * f.angular + self.translation.cross(&linear) }
    }

    /// Maps a force expressed in a to the same force expressed in b.
    #[inline]
    pub fn act_inv_force(&self, f: &Force) -> Force {
        let rt = self.rotation.transpose();
        Force {
            linear: rt * f.linear,
            angular: rt * (f.angular - self.translation.cross(&f.linear)),
        }
    }

    /// Maps a rigid-body inertia expressed in b to the same inertia expressed in a.
    #[inline]
    pub fn act_inertia(&self, i: &Inertia) -> Inertia {
        Inertia {
            mass: i.mass,
            com: self.rotation * i.com + self.translation,
            rotational_com: self.rotation * i.rotational_com * self.rotation.transpose(),
        }
    }

    /// Maps a 6x6 symmetric inertia (rigid or articulated, `[f; n] = I [v; w]`) expressed in b
    /// to a: `X* I X*^T`, computed block by block (about half the work of two 6x6 products).
    #[inline]
    pub fn act_inertia_matrix(&self, i: &Matrix6<f64>) -> Matrix6<f64> {
        let r = &self.rotation;
        let rt = r.transpose();
        let a: Matrix3<f64> = i.fixed_view::<3, 3>(0, 0).into();
        let b: Matrix3<f64> = i.fixed_view::<3, 3>(0, 3).into();
        let c: Matrix3<f64> = i.fixed_view::<3, 3>(3, 3).into();
        let a2 = r * a * rt;
        let b2 = r * b * rt;
        let c2 = r * c * rt;
        let t = skew(&self.translation);
        // X* = [[R, 0], [T R, R]]: TL = A', TR = B' - A' T, BR = C' + T B' - B'^T T - T A' T.
        let tr = b2 - a2 * t;
        let br = c2 + t * b2 - b2.transpose() * t - t * a2 * t;
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a2);
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&tr);
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&tr.transpose());
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&br);
        out
    }

    /// The 6x6 matrix mapping forces `[f; n]` from b to a (the dual action matrix).
    #[inline]
    pub fn to_dual_action_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(skew(&self.translation) * self.rotation));
        x
    }
}

/// A spatial motion (twist, or spatial acceleration) `[linear; angular]`.
///
/// The linear part is the velocity of the point at the expressing frame's origin (m/s, or
/// m/s^2 for spatial accelerations), the angular part the angular velocity (rad/s).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    /// Linear part.
    pub linear: Vector3<f64>,
    /// Angular part.
    pub angular: Vector3<f64>,
}

impl Motion {
    /// A motion from its two parts.
    #[inline]
    pub fn new(linear: Vector3<f64>, angular: Vector3<f64>) -> Self {
        Self { linear, angular }
    }

    /// The motion whose 6-vector is the k-th unit vector (k < 6).
    #[inline]
    pub fn unit(k: usize) -> Self {
        let mut m = Self::zero();
        if k < 3 {
            m.linear[k] = 1.0;
        } else {
            m.angular[k - 3] = 1.0;
        }
        m
    }

    /// Motion cross product `self x m` (Featherstone's `crm`).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            angular: self.angular.cross(&m.angular),
        }
    }

    /// Force cross product `self x* f` (Featherstone's `crf`).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            linear: self.angular.cross(&f.linear),
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
        }
    }

    /// Scales both parts.
    #[inline]
    pub fn scale(&self, s: f64) -> Motion {
        Motion { linear: self.linear * s, angular: self.angular * s }
    }

    /// The power `f . m`.
    #[inline]
    pub fn dot_force(&self, f: &Force) -> f64 {
        self.linear.dot(&f.linear) + self.angular.dot(&f.angular)
    }
}

/// A spatial force (wrench, or momentum) `[force; torque]`, torque about the expressing frame's
/// origin. Units N and N m (kg m/s and kg m^2/s for momenta).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Force {
    /// Linear part (force).
    pub linear: Vector3<f64>,
    /// Angular part (torque about the origin).
    pub angular: Vector3<f64>,
}

impl Force {}

/// Methods shared by the two 6-vector types: same layout, different meaning, so they stay
/// distinct types (a motion cannot be added to a force) but share this code.
macro_rules! six_vector_methods {
    ($t:ident) => {
        impl $t {
            /// The zero vector.
            #[inline]
            pub fn zero() -> Self {
                Self { linear: Vector3::zeros(), angular: Vector3::zeros() }
            }

            /// From a 6-vector `[linear; angular]`.
            #[inline]
            pub fn from_vector(v: &Vector6<f64>) -> Self {
                Self { linear: v.fixed_rows::<3>(0).into(), angular: v.fixed_rows::<3>(3).into() }
            }

            /// As a 6-vector `[linear; angular]`.
            #[inline]
            pub fn to_vector(&self) -> Vector6<f64> {
                let (l, a) = (&self.linear, &self.angular);
                Vector6::new(l.x, l.y, l.z, a.x, a.y, a.z)
            }

            /// Sum of two vectors expressed in the same frame.
            #[inline]
            pub fn add(&self, o: &$t) -> $t {
                $t { linear: self.linear + o.linear, angular: self.angular + o.angular }
            }
        }
    };
}

six_vector_methods!(Motion);
six_vector_methods!(Force);

/// A rigid-body spatial inertia, stored as mass, centre of mass and rotational inertia about
/// the centre of mass (the 10 inertial parameters), expressed in some frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the expressing frame, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, axes of the expressing frame, kg m^2.
    pub rotational_com: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// The inertia of nothing (a massless body).
    #[inline]
    pub fn zero() -> Self {
        Self { mass: 0.0, com: Vector3::zeros(), rotational_com: Matrix3::zeros() }
    }

    /// An inertia from its parameters.
    pub fn new(mass: f64, com: Vector3<f64>, rotational_com: Matrix3<f64>) -> Self {
        Self { mass, com, rotational_com }
    }

    /// The momentum `I * v` of a body moving with motion `v` (both in the same frame).
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        // f = m (v - c x w), n = Ic w + c x f: Featherstone (2008) eq. 2.63 in 10-parameter form.
        let linear = (v.linear - self.com.cross(&v.angular)) * self.mass;
        Force { linear, angular: self.rotational_com * v.angular + self.com.cross(&linear) }
    }

    /// Sum of two inertias expressed in the same frame (the composite rigid body).
    #[inline]
    pub fn add(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia {
                mass: 0.0,
                com: Vector3::zeros(),
                rotational_com: self.rotational_com + o.rotational_com,
            };
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let d1 = self.com - com;
        let d2 = o.com - com;
        // Parallel-axis theorem: I_c += m (|d|^2 1 - d d^T) for each part.
        let pa = |m: f64, d: &Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m;
        Inertia {
            mass,
            com,
            rotational_com: self.rotational_com + o.rotational_com + pa(self.mass, &d1) + pa(o.mass, &d2),
        }
    }

    /// The 6x6 spatial inertia matrix mapping `[v; w]` to `[f; n]`.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let c = skew(&self.com);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * self.mass));
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-c * self.mass));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(c * self.mass));
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&(self.rotational_com - c * c * self.mass));
        m
    }

    /// Kinetic energy `1/2 v^T I v` of a body moving with `v`, J.
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot_force(&self.mul_motion(v))
    }

    /// The principal moments of the rotational inertia about the centre of mass, ascending,
    /// kg m^2.
    pub fn principal_moments(&self) -> [f64; 3] {
        principal_moments(&self.rotational_com)
    }
}

/// The eigenvalues of a symmetric 3x3 inertia matrix, ascending, kg m^2.
pub fn principal_moments(rotational: &Matrix3<f64>) -> [f64; 3] {
    let mut moments: [f64; 3] = rotational.symmetric_eigenvalues().into();
    moments.sort_by(|a, b| a.total_cmp(b));
    moments
}

/// A spatial inertia stored about the expressing frame's origin: mass, first moment `h = m c`
/// and rotational inertia about the origin. Sums of rigid bodies are plain component sums and
/// a change of frame needs no centre of mass, which makes composite-inertia sweeps (CRBA,
/// ccrba) cheaper than with [`Inertia`]. Same physical quantity as [`Inertia`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OriginInertia {
    /// Mass, kg.
    pub mass: f64,
    /// First moment of mass `m c`, kg m.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the origin, kg m^2.
    pub rotational_origin: Matrix3<f64>,
}

impl Default for OriginInertia {
    fn default() -> Self {
        Self { mass: 0.0, first_moment: Vector3::zeros(), rotational_origin: Matrix3::zeros() }
    }
}

impl From<&Inertia> for OriginInertia {
    fn from(i: &Inertia) -> Self {
        let h = i.com * i.mass;
        // Parallel axis: I_o = I_c + m (|c|^2 1 - c c^T).
        let rotational_origin = i.rotational_com + (Matrix3::identity() * i.com.norm_squared() - i.com * i.com.transpose()) * i.mass;
        Self { mass: i.mass, first_moment: h, rotational_origin }
    }
}

impl OriginInertia {
    /// Centre of mass (origin for a massless body), m.
    #[inline]
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.first_moment / self.mass
        } else {
            Vector3::zeros()
        }
    }

    /// Adds `o` (expressed in the same frame).
    #[inline]
    pub fn add_assign(&mut self, o: &OriginInertia) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.rotational_origin += o.rotational_origin;
    }

    /// The same inertia expressed in frame a, given `a_X_b` (self is in b):
    /// `I_a = X* I_b X*^T`, block by block.
    #[inline]
    pub fn transformed(&self, a_x_b: &Se3) -> OriginInertia {
        let r = &a_x_b.rotation;
        let t = &a_x_b.translation;
        let hr = r * self.first_moment;
        let m = self.mass;
        // J' = R J R^T - m [t]x^2 - [Rh]x [t]x - [t]x [Rh]x, with [a]x [b]x = b a^T - (a.b) 1.
        let rjr = r * self.rotational_origin * r.transpose();
        let tt = t * t.transpose();
        let th = t * hr.transpose();
        let diag = m * t.norm_squared() + 2.0 * hr.dot(t);
        let rotational_origin = rjr - tt * m - th - th.transpose() + Matrix3::identity() * diag;
        OriginInertia { mass: m, first_moment: hr + t * m, rotational_origin }
    }

    /// The momentum `I * v` (both in the same frame).
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            linear: v.linear * self.mass - self.first_moment.cross(&v.angular),
            angular: self.first_moment.cross(&v.linear) + self.rotational_origin * v.angular,
        }
    }

    /// The 6x6 matrix mapping `[v; w]` to `[f; n]`.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let h = skew(&self.first_moment);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * self.mass));
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-h));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&h);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotational_origin);
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_x() -> Se3 {
        Se3::from_xyz_rpy([0.3, -0.2, 0.7], [0.4, -1.1, 2.0])
    }

    #[test]
    fn motion_transform_round_trips_and_preserves_power() {
        let x = sample_x();
        let m = Motion::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(-0.5, 0.2, 0.9));
        let f = Force { linear: Vector3::new(0.3, -1.0, 2.0), angular: Vector3::new(1.0, 0.1, -0.4) };
        let back = x.act_inv_motion(&x.act_motion(&m));
        assert!((back.to_vector() - m.to_vector()).norm() < 1e-14);
        let p_b = m.dot_force(&f);
        let p_a = x.act_motion(&m).dot_force(&x.act_force(&f));
        assert!((p_a - p_b).abs() < 1e-13);
    }

    #[test]
    fn inertia_transform_matches_the_matrix_form() {
        let x = sample_x();
        let i = Inertia::new(
            2.5,
            Vector3::new(0.1, -0.05, 0.2),
            Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.4, 0.03, -0.02, 0.03, 0.5),
        );
        let xf = x.to_dual_action_matrix();
        let expected = xf * i.to_matrix() * xf.transpose();
        assert!((x.act_inertia(&i).to_matrix() - expected).norm() < 1e-13);
        let v = Motion::new(Vector3::new(0.2, 0.1, -0.3), Vector3::new(1.0, -2.0, 0.5));
        assert!((i.mul_motion(&v).to_vector() - i.to_matrix() * v.to_vector()).norm() < 1e-13);
    }

    #[test]
    fn origin_inertia_is_the_same_matrix_and_transforms_the_same_way() {
        let x = sample_x();
        let i = Inertia::new(
            1.7,
            Vector3::new(-0.1, 0.25, 0.05),
            Matrix3::new(0.2, 0.01, 0.0, 0.01, 0.3, -0.02, 0.0, -0.02, 0.25),
        );
        let o = OriginInertia::from(&i);
        assert!((o.to_matrix() - i.to_matrix()).norm() < 1e-14);
        assert!((o.transformed(&x).to_matrix() - x.act_inertia(&i).to_matrix()).norm() < 1e-13);
        let v = Motion::new(Vector3::new(0.2, 0.1, -0.3), Vector3::new(1.0, -2.0, 0.5));
        assert!((o.mul_motion(&v).to_vector() - i.mul_motion(&v).to_vector()).norm() < 1e-13);
        assert!((o.com() - i.com).norm() < 1e-15);
    }

    #[test]
    fn blockwise_inertia_matrix_transform_equals_the_matrix_product() {
        let x = sample_x();
        // An articulated inertia is symmetric but not a rigid-body inertia: use a generic one.
        let mut i = Matrix6::from_fn(|r, c| ((r * 7 + c * 3) % 11) as f64 * 0.1 - 0.4);
        i = i * i.transpose() + Matrix6::identity();
        let xf = x.to_dual_action_matrix();
        assert!((x.act_inertia_matrix(&i) - xf * i * xf.transpose()).amax() < 1e-13);
    }

    #[test]
    fn composite_inertia_equals_the_sum_of_the_matrices() {
        let a = Inertia::new(1.0, Vector3::new(0.1, 0.0, 0.0), Matrix3::identity() * 0.01);
        let b = Inertia::new(3.0, Vector3::new(-0.2, 0.3, 0.1), Matrix3::identity() * 0.02);
        assert!((a.add(&b).to_matrix() - (a.to_matrix() + b.to_matrix())).norm() < 1e-14);
    }
}
