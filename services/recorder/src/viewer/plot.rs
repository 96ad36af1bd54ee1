//! The plot channels: a few numbers per sample as JSON, for Foxglove's Plot panel (message path
//! e.g. `/plot/controller.com_world_m.z`), with a JSON Schema each.
//!
//! Vectors are objects `{x, y, z}` and per-leg values objects `{fl, fr, hl, hr}`, so a path
//! reads as what it plots. The schemas here and the structs below must agree; a unit test
//! checks that every key serialized is a property of the schema and every required property is
//! serialized.

use serde::ser::{Serialize, SerializeMap, Serializer};
use shared_types::{ControllerStatus, EstimatorState, JointState, LEGS};

/// A vector as `{x, y, z}`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

impl From<[f64; 3]> for Xyz {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

/// A value per leg, by quadrant.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Legs<T> {
    fl: T,
    fr: T,
    hl: T,
    hr: T,
}

impl<T: Copy> From<[T; LEGS]> for Legs<T> {
    fn from([fl, fr, hl, hr]: [T; LEGS]) -> Self {
        Self { fl, fr, hl, hr }
    }
}

/// `/plot/controller`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ControllerPlot {
    dcm_reference_world_m: Xyz,
    dcm_estimate_world_m: Xyz,
    com_world_m: Xyz,
    vrp_world_m: Xyz,
    tick_compute_us: f64,
    tick_period_us: f64,
    overruns: u64,
    step_adjustments: u64,
    qp_iterations: u32,
    qp_status: u32,
    mode: u8,
    contact: Legs<u8>,
    touchdown_error_s: Legs<f64>,
}

impl From<&ControllerStatus> for ControllerPlot {
    fn from(s: &ControllerStatus) -> Self {
        Self {
            dcm_reference_world_m: s.dcm_reference_world_m.into(),
            dcm_estimate_world_m: s.dcm_estimate_world_m.into(),
            com_world_m: s.com_world_m.into(),
            vrp_world_m: s.vrp_world_m.into(),
            tick_compute_us: s.tick_compute_ns as f64 / 1e3,
            tick_period_us: s.tick_period_ns as f64 / 1e3,
            overruns: s.overruns,
            step_adjustments: s.step_adjustments,
            qp_iterations: s.qp_iterations,
            qp_status: s.qp_status,
            mode: s.mode,
            contact: s.contact.into(),
            touchdown_error_s: s.touchdown_error_s.into(),
        }
    }
}

/// `/plot/estimator`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EstimatorPlot {
    base_position_world_m: Xyz,
    base_height_m: f64,
    base_linear_velocity_world_m_s: Xyz,
    base_angular_velocity_body_rad_s: Xyz,
    contact: Legs<u8>,
}

impl From<&EstimatorState> for EstimatorPlot {
    fn from(s: &EstimatorState) -> Self {
        Self {
            base_position_world_m: s.world_pose_base.position_m.into(),
            base_height_m: s.world_pose_base.position_m[2],
            base_linear_velocity_world_m_s: s.base_linear_velocity_world_m_s.into(),
            base_angular_velocity_body_rad_s: s.base_angular_velocity_body_rad_s.into(),
            contact: s.contact.into(),
        }
    }
}

/// `/plot/joints`: three objects keyed by joint name.
pub struct JointsPlot<'a> {
    /// Joint names in bus order.
    pub names: &'a [String],
    /// The sample (its `len` is at most `names.len()`; validated).
    pub state: &'a JointState,
}

struct Named<'a>(&'a [String], &'a [f64]);

impl Serialize for Named<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.1.len()))?;
        for (k, v) in self.0.iter().zip(self.1) {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl Serialize for JointsPlot<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let n = (self.state.len as usize).min(self.names.len()).min(self.state.q_rad.len());
        let mut m = s.serialize_map(Some(3))?;
        m.serialize_entry("q_rad", &Named(self.names, &self.state.q_rad[..n]))?;
        m.serialize_entry("qd_rad_s", &Named(self.names, &self.state.qd_rad_s[..n]))?;
        m.serialize_entry("tau_measured_nm", &Named(self.names, &self.state.tau_measured_nm[..n]))?;
        m.end()
    }
}

macro_rules! xyz {
    () => {
        r#"{"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}, "required": ["x", "y", "z"]}"#
    };
}
macro_rules! legs {
    () => {
        r#"{"type": "object", "properties": {"fl": {"type": "number"}, "fr": {"type": "number"}, "hl": {"type": "number"}, "hr": {"type": "number"}}, "required": ["fl", "fr", "hl", "hr"]}"#
    };
}
macro_rules! named {
    () => {
        r#"{"type": "object", "additionalProperties": {"type": "number"}}"#
    };
}

/// JSON Schema of [`ControllerPlot`].
pub const CONTROLLER_SCHEMA: &str = concat!(
    r#"{"title": "cairn.plot.Controller", "type": "object", "properties": {"#,
    r#""dcm_reference_world_m": "#, xyz!(), r#", "dcm_estimate_world_m": "#, xyz!(),
    r#", "com_world_m": "#, xyz!(), r#", "vrp_world_m": "#, xyz!(),
    r#", "tick_compute_us": {"type": "number"}, "tick_period_us": {"type": "number"}"#,
    r#", "overruns": {"type": "integer"}, "step_adjustments": {"type": "integer"}"#,
    r#", "qp_iterations": {"type": "integer"}, "qp_status": {"type": "integer"}, "mode": {"type": "integer"}"#,
    r#", "contact": "#, legs!(), r#", "touchdown_error_s": "#, legs!(),
    r#"}, "required": ["dcm_reference_world_m", "dcm_estimate_world_m", "com_world_m", "vrp_world_m", "tick_compute_us", "tick_period_us", "overruns", "step_adjustments", "qp_iterations", "qp_status", "mode", "contact", "touchdown_error_s"]}"#
);

/// JSON Schema of [`EstimatorPlot`].
pub const ESTIMATOR_SCHEMA: &str = concat!(
    r#"{"title": "cairn.plot.Estimator", "type": "object", "properties": {"#,
    r#""base_position_world_m": "#, xyz!(), r#", "base_height_m": {"type": "number"}"#,
    r#", "base_linear_velocity_world_m_s": "#, xyz!(), r#", "base_angular_velocity_body_rad_s": "#, xyz!(),
    r#", "contact": "#, legs!(),
    r#"}, "required": ["base_position_world_m", "base_height_m", "base_linear_velocity_world_m_s", "base_angular_velocity_body_rad_s", "contact"]}"#
);

/// JSON Schema of [`JointsPlot`].
pub const JOINTS_SCHEMA: &str = concat!(
    r#"{"title": "cairn.plot.Joints", "type": "object", "properties": {"#,
    r#""q_rad": "#, named!(), r#", "qd_rad_s": "#, named!(), r#", "tau_measured_nm": "#, named!(),
    r#"}, "required": ["q_rad", "qd_rad_s", "tau_measured_nm"]}"#
);

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    /// Checks `value` against the subset of JSON Schema used above: types, properties,
    /// required, additionalProperties.
    fn conforms(schema: &Value, value: &Value, path: &str) {
        match schema["type"].as_str() {
            Some("object") => {
                let obj = value.as_object().unwrap_or_else(|| panic!("{path}: not an object"));
                for r in schema["required"].as_array().into_iter().flatten() {
                    assert!(obj.contains_key(r.as_str().unwrap()), "{path}: {r} missing");
                }
                for (k, v) in obj {
                    let sub = schema["properties"].get(k).or_else(|| schema.get("additionalProperties")).unwrap_or_else(|| panic!("{path}.{k}: not in the schema"));
                    conforms(sub, v, &format!("{path}.{k}"));
                }
            }
            Some("number") => assert!(value.is_number(), "{path}: not a number"),
            Some("integer") => assert!(value.is_u64() || value.is_i64(), "{path}: not an integer"),
            other => panic!("{path}: schema type {other:?}"),
        }
    }

    #[test]
    fn every_plot_matches_its_schema() {
        let mut s: ControllerStatus = bytemuck::Zeroable::zeroed();
        s.com_world_m = [0.0, 0.1, 0.55];
        s.tick_compute_ns = 123_456;
        let v = serde_json::to_value(ControllerPlot::from(&s)).unwrap();
        conforms(&serde_json::from_str(CONTROLLER_SCHEMA).unwrap(), &v, "controller");
        assert_eq!((v["com_world_m"]["z"].as_f64(), v["tick_compute_us"].as_f64()), (Some(0.55), Some(123.456)));

        let mut e: EstimatorState = bytemuck::Zeroable::zeroed();
        e.world_pose_base.position_m = [1.0, 2.0, 0.6];
        e.contact = [1, 0, 0, 1];
        let v = serde_json::to_value(EstimatorPlot::from(&e)).unwrap();
        conforms(&serde_json::from_str(ESTIMATOR_SCHEMA).unwrap(), &v, "estimator");
        assert_eq!((v["base_height_m"].as_f64(), v["contact"]["hr"].as_u64()), (Some(0.6), Some(1)));

        let mut js: JointState = bytemuck::Zeroable::zeroed();
        js.len = 2;
        js.q_rad[1] = 0.7;
        let names = ["knee".to_string(), "hip".to_string()];
        let v = serde_json::to_value(JointsPlot { names: &names, state: &js }).unwrap();
        conforms(&serde_json::from_str(JOINTS_SCHEMA).unwrap(), &v, "joints");
        assert_eq!(v["q_rad"]["hip"].as_f64(), Some(0.7));
    }
}
