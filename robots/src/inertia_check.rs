//! How the URDF loader judges inertias: each link's as written, then each body's after the
//! fixed-joint merge, then the joint-space inertia that the dynamics invert.
//!
//! The physics decides, not the look of the numbers (public URDFs carry point masses, thin
//! rods, zero-inertia sensor links and rounding-level negative moments, all harmless once
//! merged):
//! - a link's rotational inertia must be positive semi-definite within
//!   [`zero_tolerance`] (`1e-9` of its largest principal moment plus `1e-12` kg m^2); a moment
//!   below minus that is an error naming the link;
//! - a link with mass whose moments are all zero (a point mass) or partly zero (a rod) loads
//!   as written with a warning naming it, and so does a massless link with a rotational inertia;
//! - positive definiteness and the triangle inequality are judged on each body after merging:
//!   a singular body or one breaking the inequality loads with a warning;
//! - the joint-space inertia at the neutral configuration must be positive definite, judged
//!   joint by joint on its pivots (Featherstone's LTDL factorisation, eliminating from the
//!   leaves: each pivot is the inertia the joint's body and everything it carries offer about
//!   the joint's axis); a joint whose pivot is zero within tolerance is an error naming it and
//!   its body, and so is a robot without mass or whose floating base cannot rotate.

use nalgebra::{DMatrix, Matrix3};

use crate::crba::crba;
use crate::input::DynamicsInputError;
use crate::model::Model;
use crate::spatial::principal_moments;
use crate::Data;

/// Relative part of the tolerance below which a principal moment (or a joint-space pivot)
/// counts as zero: round-off in inertias written with a few significant digits.
pub const INERTIA_RELATIVE_TOLERANCE: f64 = 1e-9;

/// Absolute part of that tolerance, kg m^2 (kg for prismatic pivots): far below any part a
/// robot carries (1 g at 1 mm is 1e-9 kg m^2).
pub const INERTIA_ABSOLUTE_TOLERANCE_KG_M2: f64 = 1e-12;

/// Relative tolerance for the triangle inequality on principal moments.
const TRIANGLE_TOLERANCE: f64 = 1e-6;

/// Why a URDF's inertias cannot give well-defined dynamics. Every variant names the link or
/// joint; [`crate::UrdfLoadError::Inertia`] carries it.
#[derive(Debug, thiserror::Error)]
pub enum InertiaCheckError {
    /// A link's rotational inertia has a principal moment clearly below zero (beyond
    /// [`zero_tolerance`]): no rigid body has one.
    #[error(
        "link `{link}` ({mass} kg) has a negative principal moment of inertia (principal moments {moments:?} kg m^2): no rigid body has one"
    )]
    NegativeMoment {
        /// Link name.
        link: String,
        /// Mass, kg.
        mass: f64,
        /// Eigenvalues of the rotational inertia, ascending, kg m^2.
        moments: [f64; 3],
    },
    /// A movable joint's body, with everything it carries, has no inertia about the joint's
    /// axis (e.g. a massless leaf link): the joint's acceleration would be undefined.
    #[error(
        "joint `{joint}` moves link `{link}`, which with everything it carries has no inertia about the joint's axis ({inertia:e} at the neutral configuration): its acceleration would be undefined"
    )]
    JointWithoutInertia {
        /// Joint name.
        joint: String,
        /// The link of the body it moves.
        link: String,
        /// The joint-space pivot (articulated inertia about the axis), kg m^2 or kg.
        inertia: f64,
    },
    /// Every link is massless.
    #[error("the robot has no mass: every link is massless")]
    ZeroTotalMass,
    /// The whole robot, as one rigid body on its floating base, cannot be rotated or moved
    /// with finite effort (e.g. every mass lies on one line).
    #[error("the floating base `{link}` with everything it carries has a singular spatial inertia at the neutral configuration")]
    BaseInertiaSingular {
        /// The base link.
        link: String,
    },
    /// The mass matrix could not be evaluated for the inertia checks (cannot happen for a
    /// freshly built model; kept so that nothing is discarded).
    #[error("evaluating the mass matrix: {0}")]
    Dynamics(#[from] DynamicsInputError),
}

/// What a finding is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FindingKind {
    /// A link with mass and zero rotational inertia (within tolerance): a point mass.
    PointMass,
    /// A link with mass and one or two zero principal moments, as a thin rod has.
    ZeroMoment,
    /// A massless link with a rotational inertia.
    InertiaWithoutMass,
    /// A body of several merged links whose rotational inertia is singular, though its joint
    /// has inertia about its axis.
    BodyInertiaSingular,
    /// A body's principal moments of inertia break the triangle inequality.
    TriangleInequality,
    /// A `<collision>` mesh, which is not loaded (see [`crate::collision`]).
    MeshCollisionIgnored,
}

/// A warning raised while loading: the model loaded, but this element looked wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfFinding {
    /// What it is about.
    pub kind: FindingKind,
    /// The element, e.g. `link \`camera\``.
    pub element: String,
    /// A sentence saying what and why.
    pub message: String,
}

impl std::fmt::Display for UrdfFinding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "warning: {}: {}", self.element, self.message)
    }
}

/// The magnitude up to which a principal moment of `moments` counts as zero, kg m^2.
pub fn zero_tolerance(moments: &[f64; 3]) -> f64 {
    let largest = moments.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    INERTIA_RELATIVE_TOLERANCE * largest + INERTIA_ABSOLUTE_TOLERANCE_KG_M2
}

/// Judges one link's rotational inertia `rot` (about its centre of mass; mass already checked
/// finite and non-negative). Returns the warning it deserves, if any.
pub(crate) fn judge_link(link: &str, mass: f64, rot: &Matrix3<f64>) -> Result<Option<UrdfFinding>, InertiaCheckError> {
    let moments = principal_moments(rot);
    let tol = zero_tolerance(&moments);
    if moments[0] < -tol {
        return Err(InertiaCheckError::NegativeMoment { link: link.to_string(), mass, moments });
    }
    let zeros = moments.iter().filter(|x| x.abs() <= tol).count();
    let rounding = if moments[0] < 0.0 { " (the negative one is round-off)" } else { "" };
    let (kind, message) = match (mass > 0.0, zeros) {
        (false, 3) | (true, 0) => return Ok(None),
        (false, _) => (
            FindingKind::InertiaWithoutMass,
            format!("no mass but principal moments {moments:?} kg m^2: loaded as written"),
        ),
        (true, 3) => (
            FindingKind::PointMass,
            format!("a point mass of {mass} kg (principal moments {moments:?} kg m^2, zero within tolerance{rounding}): loaded as written"),
        ),
        (true, _) => (
            FindingKind::ZeroMoment,
            format!(
                "{zeros} of its principal moments {moments:?} kg m^2 {} zero within tolerance{rounding}, as for a thin rod: loaded as written",
                if zeros == 1 { "is" } else { "are" }
            ),
        ),
    };
    tracing::warn!(link, "{message}");
    Ok(Some(UrdfFinding { kind, element: format!("link `{link}`"), message }))
}

/// Checks the built model: total mass, the joint-space pivots at the neutral configuration,
/// then each body's merged inertia (warnings only).
pub(crate) fn check_bodies(model: &Model, findings: &mut Vec<UrdfFinding>) -> Result<(), InertiaCheckError> {
    if model.total_mass() <= 0.0 {
        return Err(InertiaCheckError::ZeroTotalMass);
    }
    check_pivots(model)?;
    for b in &model.bodies {
        if b.inertia.mass <= 0.0 {
            continue;
        }
        let moments = b.inertia.principal_moments();
        let tol = zero_tolerance(&moments);
        let element = format!("body `{}`", b.name);
        let merged = if b.merged_links.is_empty() { String::new() } else { format!(" (with merged links {:?})", b.merged_links) };
        // A single-link body's singular inertia was already reported on its link.
        if moments[0] <= tol && !b.merged_links.is_empty() {
            let message = format!(
                "the body{merged} has singular principal moments {moments:?} kg m^2; its joint still has inertia about its axis, so the dynamics are defined"
            );
            tracing::warn!(body = %b.name, "{message}");
            findings.push(UrdfFinding { kind: FindingKind::BodyInertiaSingular, element: element.clone(), message });
        }
        if moments[0] + moments[1] < moments[2] * (1.0 - TRIANGLE_TOLERANCE) {
            let message = format!(
                "the body{merged} has principal moments {moments:?} kg m^2 that break the triangle inequality ({} + {} < {}): physically impossible, loaded as written",
                moments[0], moments[1], moments[2]
            );
            tracing::warn!(body = %b.name, "{message}");
            findings.push(UrdfFinding { kind: FindingKind::TriangleInequality, element, message });
        }
    }
    Ok(())
}

/// The LTDL pivots of the mass matrix at the neutral configuration, checked from the leaves
/// to the base (Featherstone 2008, table 6.3). A pivot is final when its row is reached,
/// because only descendants (higher indices) update it.
fn check_pivots(model: &Model) -> Result<(), InertiaCheckError> {
    let mut data = Data::new(model);
    crba(model, &mut data, &model.neutral())?;
    let mut h: DMatrix<f64> = data.mass_matrix.clone();
    // Parent of each velocity coordinate: the base's six form a chain, a joint hangs from its
    // parent body's last coordinate.
    let mut parent: Vec<Option<usize>> = (0..model.nv).map(|k| k.checked_sub(1).filter(|_| k < 6)).collect();
    let mut owner = vec![0usize; model.nv];
    for (b, body) in model.bodies.iter().enumerate().skip(1) {
        let p = body.parent.unwrap_or(0);
        parent[body.idx_v] = Some(if p == 0 { 5 } else { model.bodies[p].idx_v });
        owner[body.idx_v] = b;
    }
    for k in (0..model.nv).rev() {
        let pivot = h[(k, k)];
        let tol = INERTIA_RELATIVE_TOLERANCE * data.mass_matrix[(k, k)].abs() + INERTIA_ABSOLUTE_TOLERANCE_KG_M2;
        if pivot.is_nan() || pivot <= tol {
            let body = &model.bodies[owner[k]];
            return Err(if k < 6 {
                InertiaCheckError::BaseInertiaSingular { link: body.name.clone() }
            } else {
                InertiaCheckError::JointWithoutInertia { joint: body.joint_name.clone(), link: body.name.clone(), inertia: pivot }
            });
        }
        let mut i = parent[k];
        while let Some(ii) = i {
            let a = h[(k, ii)] / pivot;
            let mut j = Some(ii);
            while let Some(jj) = j {
                h[(ii, jj)] -= a * h[(k, jj)];
                j = parent[jj];
            }
            h[(k, ii)] = a;
            i = parent[ii];
        }
    }
    Ok(())
}
