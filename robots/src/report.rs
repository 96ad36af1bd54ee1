//! The reports behind `cairn dyn` and `cairn check-urdf`, as pure functions.
//!
//! Owns the JSON schema of `cairn dyn` (input [`DynStates`], output [`DynReport`]), the joint
//! reordering between a caller's joint order and the model's, and the text of `cairn
//! check-urdf`. The CLI files only read files and print; tests drive these functions directly.

use std::fmt::Write as _;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::aba::aba;
use crate::centroidal::{ccrba, center_of_mass, centroidal_momentum_time_variation};
use crate::crba::crba;
use crate::forward_kinematics::forward_kinematics_acceleration;
use crate::input::DynamicsInputError;
use crate::jacobian::{compute_joint_jacobians, frame_classical_acceleration, frame_jacobian};
use crate::model::{Model, ReferenceFrame};
use crate::rnea::{nonlinear_effects, rnea};
use crate::urdf::{LoadedUrdf, UrdfLoadError};
use crate::Data;

/// Input of `cairn dyn`: states in the crate's q/v convention, joints in `joint_names` order.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DynStates {
    /// Every one-dof joint of the model, once, in the order the sample vectors use.
    pub joint_names: Vec<String>,
    /// Frame or link names whose position, Jacobian and drift to report.
    pub feet: Vec<String>,
    /// The states.
    pub samples: Vec<DynSample>,
}

/// One state.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DynSample {
    /// Configuration, nq.
    pub q: Vec<f64>,
    /// Velocity, nv.
    pub v: Vec<f64>,
    /// Acceleration for inverse dynamics, nv.
    pub a: Vec<f64>,
    /// Joint torques for forward dynamics (base wrench zero), one per joint.
    pub tau: Vec<f64>,
}

/// Output of `cairn dyn`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DynReport {
    /// Joint order of every vector and matrix below (after the six base coordinates).
    pub joint_names: Vec<String>,
    /// Configuration dimension.
    pub nq: usize,
    /// Velocity dimension.
    pub nv: usize,
    /// One entry per input sample.
    pub samples: Vec<DynSampleReport>,
}

/// The quantities at one state. Matrices are lists of rows.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct DynSampleReport {
    /// Mass matrix, nv x nv.
    pub M: Vec<Vec<f64>>,
    /// Nonlinear effects C v + g, nv.
    pub nle: Vec<f64>,
    /// Inverse dynamics at (q, v, a), nv.
    pub rnea: Vec<f64>,
    /// Forward dynamics at (q, v, [0; 6] ++ tau), nv.
    pub aba: Vec<f64>,
    /// Centre of mass, world, m.
    pub com: Vec<f64>,
    /// Centre-of-mass velocity, world, m/s.
    pub vcom: Vec<f64>,
    /// Centroidal momentum matrix, 6 x nv.
    pub Ag: Vec<Vec<f64>>,
    /// dA_g v, 6.
    pub dAg_v: Vec<f64>,
    /// One entry per requested foot.
    pub feet: Vec<FootReport>,
}

/// Foot quantities, world-aligned.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct FootReport {
    /// Frame name as requested.
    pub name: String,
    /// Position in world, m.
    pub pos: Vec<f64>,
    /// Linear Jacobian, 3 x nv, world-aligned.
    pub J_lin: Vec<Vec<f64>>,
    /// Linear drift dJ v (classical acceleration at zero a), world-aligned, m/s^2.
    pub acc_drift_lin: Vec<f64>,
}

/// Why a `cairn dyn` report could not be built.
#[derive(Debug, thiserror::Error)]
pub enum DynReportError {
    /// A name in `joint_names` is not a one-dof joint of the model.
    #[error("joint_names[{index}] = `{name}` is not a movable joint of the model (joints: {known:?})")]
    UnknownJoint {
        /// Position in `joint_names`.
        index: usize,
        /// The name.
        name: String,
        /// The model's joints.
        known: Vec<String>,
    },
    /// A joint is listed twice.
    #[error("joint `{name}` appears twice in joint_names")]
    DuplicateJoint {
        /// The name.
        name: String,
    },
    /// A model joint is missing from `joint_names`.
    #[error("joint `{name}` of the model is missing from joint_names")]
    MissingJoint {
        /// The name.
        name: String,
    },
    /// A foot names no frame or link of the model.
    #[error("feet[{index}] = `{name}` is neither a frame nor a link of the model")]
    UnknownFoot {
        /// Position in `feet`.
        index: usize,
        /// The name.
        name: String,
    },
    /// A sample vector has the wrong length.
    #[error("samples[{sample}].{field} has length {got}, expected {expected}")]
    WrongLength {
        /// Sample index.
        sample: usize,
        /// `q`, `v`, `a` or `tau`.
        field: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A sample holds NaN or infinity.
    #[error("samples[{sample}].{field} holds a non-finite number")]
    NonFinite {
        /// Sample index.
        sample: usize,
        /// Field name.
        field: &'static str,
    },
    /// An algorithm rejected its input (cannot happen after the checks above; kept for honesty).
    #[error("samples[{sample}]: {source}")]
    Dynamics {
        /// Sample index.
        sample: usize,
        /// Underlying error.
        source: DynamicsInputError,
    },
}

/// Maps a caller's joint order onto the model: `user_to_model_v[k]` is the model velocity index
/// of the caller's velocity index k (identity on the base block). Same for q.
struct JointMap {
    v: Vec<usize>,
    q: Vec<usize>,
}

impl JointMap {
    fn new(model: &Model, joint_names: &[String]) -> Result<Self, DynReportError> {
        let mut v: Vec<usize> = (0..6).collect();
        let mut q: Vec<usize> = (0..7).collect();
        let mut used = vec![false; model.nbodies()];
        for (index, name) in joint_names.iter().enumerate() {
            let b = model.body_of_joint(name).ok_or_else(|| DynReportError::UnknownJoint {
                index,
                name: name.clone(),
                known: model.joint_names().iter().map(|s| s.to_string()).collect(),
            })?;
            if used[b] {
                return Err(DynReportError::DuplicateJoint { name: name.clone() });
            }
            used[b] = true;
            v.push(model.bodies[b].idx_v);
            q.push(model.bodies[b].idx_q);
        }
        if let Some(b) = (1..model.nbodies()).find(|&b| !used[b]) {
            return Err(DynReportError::MissingJoint { name: model.bodies[b].joint_name.clone() });
        }
        Ok(Self { v, q })
    }

    fn to_model(idx: &[usize], user: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; user.len()];
        for (k, &m) in idx.iter().enumerate() {
            out[m] = user[k];
        }
        out
    }

    fn vec_to_user(&self, model_vec: &[f64]) -> Vec<f64> {
        self.v.iter().map(|&m| model_vec[m]).collect()
    }

    fn rows_to_user(&self, m: &DMatrix<f64>, rows: usize, permute_rows: bool) -> Vec<Vec<f64>> {
        (0..rows)
            .map(|r| {
                let mr = if permute_rows { self.v[r] } else { r };
                self.v.iter().map(|&c| m[(mr, c)]).collect()
            })
            .collect()
    }
}

/// Builds the `cairn dyn` report for `states` on `model`.
pub fn dyn_report(model: &Model, states: &DynStates) -> Result<DynReport, DynReportError> {
    let map = JointMap::new(model, &states.joint_names)?;
    let mut feet = Vec::with_capacity(states.feet.len());
    for (index, name) in states.feet.iter().enumerate() {
        feet.push(model.frame_id(name).ok_or_else(|| DynReportError::UnknownFoot { index, name: name.clone() })?);
    }
    let nj = model.nbodies() - 1;
    let mut data = Data::new(model);
    let mut jac = DMatrix::zeros(6, model.nv);
    let mut samples = Vec::with_capacity(states.samples.len());
    for (sample, s) in states.samples.iter().enumerate() {
        for (field, x, expected) in [("q", &s.q, model.nq), ("v", &s.v, model.nv), ("a", &s.a, model.nv), ("tau", &s.tau, nj)] {
            if x.len() != expected {
                return Err(DynReportError::WrongLength { sample, field, expected, got: x.len() });
            }
            if x.iter().any(|v| !v.is_finite()) {
                return Err(DynReportError::NonFinite { sample, field });
            }
        }
        let q = JointMap::to_model(&map.q, &s.q);
        let v = JointMap::to_model(&map.v, &s.v);
        let a = JointMap::to_model(&map.v, &s.a);
        let mut tau_user = vec![0.0; 6];
        tau_user.extend_from_slice(&s.tau);
        let tau = JointMap::to_model(&map.v, &tau_user);
        let zero = vec![0.0; model.nv];
        let dynerr = |source| DynReportError::Dynamics { sample, source };

        crba(model, &mut data, &q).map_err(dynerr)?;
        let m = map.rows_to_user(&data.mass_matrix, model.nv, true);
        nonlinear_effects(model, &mut data, &q, &v).map_err(dynerr)?;
        let nle = map.vec_to_user(data.nle.as_slice());
        rnea(model, &mut data, &q, &v, &a).map_err(dynerr)?;
        let rnea_out = map.vec_to_user(data.tau.as_slice());
        aba(model, &mut data, &q, &v, &tau).map_err(dynerr)?;
        let aba_out = map.vec_to_user(data.ddq.as_slice());
        center_of_mass(model, &mut data, &q, &v).map_err(dynerr)?;
        let com = data.com.as_slice().to_vec();
        let vcom = data.vcom.as_slice().to_vec();
        ccrba(model, &mut data, &q, &v).map_err(dynerr)?;
        let ag = map.rows_to_user(&data.ag, 6, false);
        centroidal_momentum_time_variation(model, &mut data, &q, &v, &zero).map_err(dynerr)?;
        let dag_v = data.dhg.as_slice().to_vec();

        compute_joint_jacobians(model, &mut data, &q).map_err(dynerr)?;
        let mut foot_reports = Vec::with_capacity(feet.len());
        for (k, &fid) in feet.iter().enumerate() {
            frame_jacobian(model, &data, fid, ReferenceFrame::LocalWorldAligned, &mut jac).map_err(dynerr)?;
            foot_reports.push(FootReport {
                name: states.feet[k].clone(),
                pos: data.world_X_frame[fid].translation.as_slice().to_vec(),
                J_lin: map.rows_to_user(&jac, 3, false),
                acc_drift_lin: Vec::new(),
            });
        }
        forward_kinematics_acceleration(model, &mut data, &q, &v, &zero).map_err(dynerr)?;
        for (k, &fid) in feet.iter().enumerate() {
            let acc = frame_classical_acceleration(model, &data, fid, ReferenceFrame::LocalWorldAligned).map_err(dynerr)?;
            foot_reports[k].acc_drift_lin = acc.linear.as_slice().to_vec();
        }
        samples.push(DynSampleReport {
            M: m,
            nle,
            rnea: rnea_out,
            aba: aba_out,
            com,
            vcom,
            Ag: ag,
            dAg_v: dag_v,
            feet: foot_reports,
        });
    }
    Ok(DynReport { joint_names: states.joint_names.clone(), nq: model.nq, nv: model.nv, samples })
}

/// The `cairn check-urdf` report: `ok` is false when the URDF did not load.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckUrdfReport {
    /// True when the model loaded (warnings allowed).
    pub ok: bool,
    /// Human-readable text: tree, masses, limits, findings, or the error.
    pub text: String,
}

/// Formats the outcome of loading a URDF: the tree with masses and limits, then every finding.
pub fn check_urdf_report(source: &str, loaded: &Result<LoadedUrdf, UrdfLoadError>) -> CheckUrdfReport {
    let mut t = String::new();
    let loaded = match loaded {
        Err(e) => {
            let _ = writeln!(t, "{source}: error: {e}");
            return CheckUrdfReport { ok: false, text: t };
        }
        Ok(l) => l,
    };
    let m = &loaded.model;
    let _ = writeln!(
        t,
        "{source}: robot `{}`: {} bodies, {} movable joints, nq {}, nv {}, total mass {:.6} kg",
        m.name,
        m.nbodies(),
        m.nbodies() - 1,
        m.nq,
        m.nv,
        m.total_mass()
    );
    let _ = writeln!(
        t,
        "tree (body after merging fixed links: mass, centre of mass in the body frame, principal moments about it):"
    );
    write_subtree(&mut t, m, 0, 1);
    if loaded.findings.is_empty() {
        let _ = writeln!(t, "findings: none");
    } else {
        let _ = writeln!(t, "findings: {}", loaded.findings.len());
        for f in &loaded.findings {
            let _ = writeln!(t, "  {f}");
        }
    }
    CheckUrdfReport { ok: true, text: t }
}

fn write_subtree(t: &mut String, m: &Model, body: usize, depth: usize) {
    let b = &m.bodies[body];
    let pad = "  ".repeat(depth);
    let joint = match (&b.joint, &b.limits) {
        (crate::model::JointKind::FreeFlyer, _) => "free-flyer `root_joint`".to_string(),
        (kind, limits) => {
            let s = kind.subspace();
            let axis = if s.angular.norm() > 0.0 { s.angular } else { s.linear };
            let unit = if matches!(kind, crate::model::JointKind::Prismatic { .. }) { ("m", "N", "m/s") } else { ("rad", "N m", "rad/s") };
            let lim = limits.map_or("no limits".to_string(), |l| {
                format!(
                    "position [{}, {}] {}, effort {} {}, velocity {} {}",
                    l.lower, l.upper, unit.0, l.effort, unit.1, l.velocity, unit.2
                )
            });
            format!("{} `{}` axis [{:.6}, {:.6}, {:.6}], {}", kind.type_name(), b.joint_name, axis.x, axis.y, axis.z, lim)
        }
    };
    let merged = if b.merged_links.is_empty() { String::new() } else { format!(", merged links {:?}", b.merged_links) };
    let c = b.inertia.com;
    let [i0, i1, i2] = b.inertia.principal_moments();
    let _ = writeln!(
        t,
        "{pad}{} via {joint}: mass {:.6} kg, com [{:.6}, {:.6}, {:.6}] m, principal moments [{i0:.6e}, {i1:.6e}, {i2:.6e}] kg m^2{merged}",
        b.name, b.inertia.mass, c.x, c.y, c.z
    );
    for (child, cb) in m.bodies.iter().enumerate() {
        if cb.parent == Some(body) {
            write_subtree(t, m, child, depth + 1);
        }
    }
}

/// The model `cairn dyn` works on: the URDF alone, or with a robot config whose feet become
/// frames (the config's own `urdf` key is overridden by `urdf`). Returns the URDF's warnings too.
pub fn load_dyn_model(
    urdf: &std::path::Path,
    config: Option<&std::path::Path>,
) -> Result<(Model, Vec<crate::urdf::UrdfFinding>), crate::config::RobotLoadError> {
    match config {
        Some(c) => {
            let robot = crate::config::load_robot(c, Some(urdf))?;
            Ok((robot.model, robot.findings))
        }
        None => {
            let loaded = crate::urdf::load_urdf_file(urdf)?;
            Ok((loaded.model, loaded.findings))
        }
    }
}

/// The `cairn check-urdf --json` report: the same facts as [`check_urdf_report`] for scripts.
/// Infinite limits (continuous joints) serialise as `null`.
pub fn check_urdf_json(source: &str, loaded: &Result<LoadedUrdf, UrdfLoadError>) -> serde_json::Value {
    use serde_json::json;
    let loaded = match loaded {
        Err(e) => return json!({ "source": source, "ok": false, "error": e.to_string() }),
        Ok(l) => l,
    };
    let m = &loaded.model;
    let bodies: Vec<serde_json::Value> = m
        .bodies
        .iter()
        .map(|b| {
            json!({
                "link": b.name,
                "joint": b.joint_name,
                "joint_type": b.joint.type_name(),
                "parent_link": b.parent.map(|p| m.bodies[p].name.clone()),
                "mass_kg": b.inertia.mass,
                "com_m": b.inertia.com.as_slice(),
                "principal_moments_kg_m2": b.inertia.principal_moments(),
                "merged_links": b.merged_links,
                "limits": b.limits.map(|l| json!({
                    "lower": l.lower, "upper": l.upper, "effort": l.effort, "velocity": l.velocity
                })),
            })
        })
        .collect();
    let findings: Vec<serde_json::Value> = loaded
        .findings
        .iter()
        .map(|f| json!({ "element": f.element, "kind": format!("{:?}", f.kind), "message": f.message }))
        .collect();
    json!({
        "source": source,
        "ok": true,
        "robot": m.name,
        "nq": m.nq,
        "nv": m.nv,
        "total_mass_kg": m.total_mass(),
        "bodies": bodies,
        "findings": findings,
    })
}
