//! Leg inverse kinematics: joint angles that put a foot at a target given in the base frame.
//!
//! Owns [`LegIk`]. For the hip-roll / hip-pitch / knee leg (joint axes x, y, y with
//! axis-aligned placements, as on LLAMA and most quadrupeds) it solves in closed form: the roll
//! angle from the foot's lateral offset, then a planar two-link problem (law of cosines). Other
//! leg shapes fall back to damped least squares (Levenberg-Marquardt on the position error),
//! clamped to the joint limits. Either way an unreachable target, or one reachable only outside
//! the joint limits, is reported as an error instead of returning a wrong posture.
//!
//! It reads the model and, for the numeric solver, uses a caller's [`Data`] as scratch. Unlike the
//! dynamics sweeps it allocates a few small vectors per call: it plans postures, it is not part
//! of the zero-allocation control-rate set.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::data::Data;
use crate::forward_kinematics::{placements, update_frame_placements};
use crate::jacobian::{compute_joint_jacobians, frame_jacobian};
use crate::model::{JointKind, Model, ReferenceFrame};

/// Why a leg IK could not be set up for a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LegIkBuildError {
    /// The frame index is out of range.
    #[error("frame index {frame} is out of range")]
    UnknownFrame {
        /// Index given.
        frame: usize,
    },
    /// The frame is on the base: no joint moves it.
    #[error("frame `{frame}` is on the floating base: no joint moves it")]
    NoJoints {
        /// Frame name.
        frame: String,
    },
}

/// Why a target could not be reached.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LegIkSolveError {
    /// The target is outside the leg's workspace.
    #[error("foot `{foot}` cannot reach the target: {reason}")]
    Unreachable {
        /// Foot frame name.
        foot: String,
        /// Why, with the distances involved.
        reason: String,
    },
    /// The target is reachable only with a joint outside its limits.
    #[error("foot `{foot}`: reaching the target needs joint `{joint}` at {angle_rad} rad, outside [{lower}, {upper}]")]
    OutsideLimits {
        /// Foot frame name.
        foot: String,
        /// Joint name.
        joint: String,
        /// Angle needed, rad.
        angle_rad: f64,
        /// Lower limit, rad.
        lower: f64,
        /// Upper limit, rad.
        upper: f64,
    },
    /// The target holds NaN or infinity.
    #[error("foot `{foot}`: the target is not finite")]
    NonFiniteTarget {
        /// Foot frame name.
        foot: String,
    },
}

/// Closed-form geometry of a roll-pitch-pitch leg, read from the model.
#[derive(Clone, Debug, PartialEq)]
struct RollPitchPitch {
    /// Roll joint position in the base frame.
    hip: Vector3<f64>,
    /// Axis signs (+1 or -1) of roll (x), pitch (y), knee (y).
    signs: [f64; 3],
    /// Pitch joint in the roll frame.
    pitch_offset: Vector3<f64>,
    /// Knee joint in the thigh frame.
    knee_offset: Vector3<f64>,
    /// Foot point in the shank frame.
    foot_offset: Vector3<f64>,
}

#[derive(Clone, Debug, PartialEq)]
enum Method {
    Analytic(RollPitchPitch),
    Numeric,
}

/// Inverse kinematics of one leg (the joints between the base and a foot frame).
#[derive(Clone, Debug, PartialEq)]
pub struct LegIk {
    foot_frame: usize,
    /// Bodies of the leg's joints, base to foot.
    bodies: Vec<usize>,
    method: Method,
}

/// Which axis a unit vector is, with its sign, within 1e-12.
fn aligned(axis: &Vector3<f64>, k: usize) -> Option<f64> {
    let others = (0..3).filter(|&i| i != k).all(|i| axis[i].abs() < 1e-12);
    (others && (axis[k].abs() - 1.0).abs() < 1e-12).then(|| axis[k].signum())
}

fn is_identity(r: &Matrix3<f64>) -> bool {
    (r - Matrix3::identity()).amax() < 1e-12
}

impl LegIk {
    /// IK for the leg ending at `foot_frame`: closed form when the leg is roll-pitch-pitch
    /// (axes x, y, y; placements without rotation; base-mounted), numeric otherwise.
    pub fn for_foot(model: &Model, foot_frame: usize) -> Result<Self, LegIkBuildError> {
        let mut ik = Self::numeric(model, foot_frame)?;
        if let Some(g) = Self::roll_pitch_pitch(model, &ik.bodies, foot_frame) {
            ik.method = Method::Analytic(g);
        }
        Ok(ik)
    }

    /// IK for the leg ending at `foot_frame`, always with the numeric solver.
    pub fn numeric(model: &Model, foot_frame: usize) -> Result<Self, LegIkBuildError> {
        let frame = model.frames.get(foot_frame).ok_or(LegIkBuildError::UnknownFrame { frame: foot_frame })?;
        let mut bodies = Vec::new();
        let mut b = frame.body;
        while let Some(p) = model.bodies[b].parent {
            bodies.push(b);
            b = p;
        }
        if bodies.is_empty() {
            return Err(LegIkBuildError::NoJoints { frame: frame.name.clone() });
        }
        bodies.reverse();
        Ok(Self { foot_frame, bodies, method: Method::Numeric })
    }

    fn roll_pitch_pitch(model: &Model, bodies: &[usize], foot_frame: usize) -> Option<RollPitchPitch> {
        let [roll, pitch, knee] = <[usize; 3]>::try_from(bodies).ok()?;
        let axis = |b: usize, k: usize| match model.bodies[b].joint {
            JointKind::Revolute { axis, .. } => aligned(&axis, k),
            _ => None,
        };
        let signs = [axis(roll, 0)?, axis(pitch, 1)?, axis(knee, 1)?];
        let frame = &model.frames[foot_frame];
        let unrotated = [roll, pitch, knee].iter().all(|&b| is_identity(&model.bodies[b].parent_X_joint.rotation))
            && is_identity(&frame.body_X_frame.rotation);
        unrotated.then(|| RollPitchPitch {
            hip: model.bodies[roll].parent_X_joint.translation,
            signs,
            pitch_offset: model.bodies[pitch].parent_X_joint.translation,
            knee_offset: model.bodies[knee].parent_X_joint.translation,
            foot_offset: frame.body_X_frame.translation,
        })
    }

    /// True when the closed-form solver is used.
    pub fn is_analytic(&self) -> bool {
        matches!(self.method, Method::Analytic(_))
    }

    /// Bodies whose joints this leg moves, base to foot (index with `model.bodies`).
    pub fn bodies(&self) -> &[usize] {
        &self.bodies
    }

    /// Joint angles (base to foot, rad) putting the foot at `base_p_foot` (m, base frame).
    /// `initial` (one angle per leg joint) seeds the numeric solver and picks the closed-form
    /// branch nearest to it; `data` is scratch for the numeric solver.
    pub fn solve(
        &self,
        model: &Model,
        data: &mut Data,
        base_p_foot: &Vector3<f64>,
        initial: &[f64],
    ) -> Result<Vec<f64>, LegIkSolveError> {
        let foot = model.frames[self.foot_frame].name.clone();
        if base_p_foot.iter().any(|x| !x.is_finite()) {
            return Err(LegIkSolveError::NonFiniteTarget { foot });
        }
        let q = match &self.method {
            Method::Analytic(g) => self.solve_analytic(model, g, base_p_foot, initial, &foot)?,
            Method::Numeric => self.solve_numeric(model, data, base_p_foot, initial, &foot)?,
        };
        Ok(q)
    }

    fn check_limits(&self, model: &Model, q: &[f64], foot: &str) -> Result<(), LegIkSolveError> {
        for (&b, &angle) in self.bodies.iter().zip(q) {
            if let Some(l) = model.bodies[b].limits {
                if angle < l.lower - 1e-12 || angle > l.upper + 1e-12 {
                    return Err(LegIkSolveError::OutsideLimits {
                        foot: foot.to_string(),
                        joint: model.bodies[b].joint_name.clone(),
                        angle_rad: angle,
                        lower: l.lower,
                        upper: l.upper,
                    });
                }
            }
        }
        Ok(())
    }

    fn solve_analytic(
        &self,
        model: &Model,
        g: &RollPitchPitch,
        target: &Vector3<f64>,
        initial: &[f64],
        foot: &str,
    ) -> Result<Vec<f64>, LegIkSolveError> {
        let unreachable = |reason: String| LegIkSolveError::Unreachable { foot: foot.to_string(), reason };
        let d = target - g.hip;
        // Roll: in the roll frame the leg lies in the plane y = w; the target's (y, z) is that
        // plane's point (w, zr) turned by the roll angle, so zr = +-sqrt(r^2 - w^2).
        let w = g.pitch_offset.y + g.knee_offset.y + g.foot_offset.y;
        let r2 = d.y * d.y + d.z * d.z;
        if r2 < w * w {
            return Err(unreachable(format!(
                "the target is {:.4} m from the hip roll axis, closer than the leg's lateral offset {:.4} m",
                r2.sqrt(),
                w.abs()
            )));
        }
        // Planar problem in the roll frame's x-z plane, relative to the pitch joint. With
        // u = z + i x, a rotation by theta about y multiplies u by e^(i theta).
        let (ax, az) = (g.knee_offset.x, g.knee_offset.z);
        let (bx, bz) = (g.foot_offset.x, g.foot_offset.z);
        let (aa, bb) = (ax * ax + az * az, bx * bx + bz * bz);
        // |a + R(knee) b|^2 = |a|^2 + |b|^2 + 2 (A cos + B sin) must equal the squared distance.
        let (ca, cb) = (ax * bx + az * bz, ax * bz - az * bx);
        let amp = (ca * ca + cb * cb).sqrt();
        let phi = cb.atan2(ca);
        let mut candidates = Vec::with_capacity(4);
        let mut nearest_distance = f64::INFINITY;
        // Two roll branches: the leg's plane point (w, zr) with the foot below or above the hip.
        for zr in [-(r2 - w * w).sqrt(), (r2 - w * w).sqrt()] {
            let roll = d.z.atan2(d.y) - zr.atan2(w);
            let (tx, tz) = (d.x - g.pitch_offset.x, zr - g.pitch_offset.z);
            let dd = tx * tx + tz * tz;
            nearest_distance = nearest_distance.min(dd.sqrt());
            let k = (dd - aa - bb) / 2.0;
            if amp == 0.0 || k.abs() > amp {
                continue;
            }
            let spread = (k / amp).clamp(-1.0, 1.0).acos();
            for knee in [phi + spread, phi - spread] {
                let (c, s) = (knee.cos(), knee.sin());
                let (ux, uz) = (ax + bx * c + bz * s, az - bx * s + bz * c);
                let pitch = tx.atan2(tz) - ux.atan2(uz);
                candidates.push(vec![wrap(roll * g.signs[0]), wrap(pitch * g.signs[1]), wrap(knee * g.signs[2])]);
            }
        }
        if candidates.is_empty() {
            let (lo, hi) = ((aa.sqrt() - bb.sqrt()).abs(), aa.sqrt() + bb.sqrt());
            return Err(unreachable(format!(
                "the target is {nearest_distance:.4} m from the hip pitch axis; the leg reaches {lo:.4} m to {hi:.4} m"
            )));
        }
        // Prefer a branch within limits, then the one nearest the initial guess.
        let distance = |q: &[f64]| q.iter().zip(initial).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        candidates.sort_by(|a, b| distance(a).total_cmp(&distance(b)));
        let mut first_error = None;
        for q in candidates {
            match self.check_limits(model, &q, foot) {
                Ok(()) => return Ok(q),
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        Err(first_error.unwrap_or_else(|| unreachable("no branch".to_string())))
    }

    fn solve_numeric(
        &self,
        model: &Model,
        data: &mut Data,
        target: &Vector3<f64>,
        initial: &[f64],
        foot: &str,
    ) -> Result<Vec<f64>, LegIkSolveError> {
        const MAX_ITERATIONS: usize = 200;
        const TOLERANCE_M: f64 = 1e-10;
        // Accepted residual: beyond this the target is called unreachable (1 um).
        const REACHED_M: f64 = 1e-6;
        let n = self.bodies.len();
        let mut q = model.neutral();
        for (k, &b) in self.bodies.iter().enumerate() {
            q[model.bodies[b].idx_q] = initial.get(k).copied().unwrap_or(0.0);
        }
        let mut jac = DMatrix::zeros(6, model.nv);
        let foot_error = |q: &[f64], data: &mut Data| {
            placements(model, data, q);
            update_frame_placements(model, data);
            target - data.world_X_frame[self.foot_frame].translation
        };
        let mut err = foot_error(&q, data);
        let mut residual = err.norm();
        let mut candidate = q.clone();
        // Levenberg-Marquardt: the damping (m^2) grows when a step fails and shrinks when one
        // succeeds, so steps near singularities stay short and converge fast elsewhere.
        let mut lambda2 = 1e-4;
        for _ in 0..MAX_ITERATIONS {
            if residual < TOLERANCE_M || lambda2 > 1e4 {
                break;
            }
            // The base sits at the origin with identity orientation, so world = base frame.
            let _ = compute_joint_jacobians(model, data, &q);
            let _ = frame_jacobian(model, data, self.foot_frame, ReferenceFrame::LocalWorldAligned, &mut jac);
            let mut jl = DMatrix::zeros(3, n);
            for (k, &b) in self.bodies.iter().enumerate() {
                for r in 0..3 {
                    jl[(r, k)] = jac[(r, model.bodies[b].idx_v)];
                }
            }
            let jjt = &jl * jl.transpose() + DMatrix::identity(3, 3) * lambda2;
            let Some(step) = jjt.lu().solve(&nalgebra::DVector::from_column_slice(err.as_slice())) else {
                lambda2 *= 8.0;
                continue;
            };
            let mut dq = jl.transpose() * step;
            // At most 0.5 rad per joint per step: the linearisation is not trusted further.
            let largest = dq.amax();
            if largest > 0.5 {
                dq *= 0.5 / largest;
            }
            candidate.copy_from_slice(&q);
            for (k, &b) in self.bodies.iter().enumerate() {
                let i = model.bodies[b].idx_q;
                let mut x = q[i] + dq[k];
                if let Some(l) = model.bodies[b].limits {
                    x = x.clamp(l.lower, l.upper);
                }
                candidate[i] = x;
            }
            let cand_err = foot_error(&candidate, data);
            if cand_err.norm() < residual {
                q.copy_from_slice(&candidate);
                err = cand_err;
                residual = err.norm();
                lambda2 = (lambda2 / 4.0).max(1e-12);
            } else {
                lambda2 *= 8.0;
            }
        }
        if residual > REACHED_M {
            return Err(LegIkSolveError::Unreachable {
                foot: foot.to_string(),
                reason: format!("the closest posture within the joint limits leaves the foot {residual:.3e} m away"),
            });
        }
        Ok(self.bodies.iter().map(|&b| q[model.bodies[b].idx_q]).collect())
    }
}

/// Wraps an angle to (-pi, pi].
fn wrap(a: f64) -> f64 {
    let t = a.rem_euclid(2.0 * std::f64::consts::PI);
    if t > std::f64::consts::PI {
        t - 2.0 * std::f64::consts::PI
    } else {
        t
    }
}
