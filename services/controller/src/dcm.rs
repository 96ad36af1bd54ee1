//! The DCM plan (paper section 5.1.1, eqs 5-8, Figure 13): a reference divergent component of
//! motion from the VRP waypoints of the contact phases, computed backwards in time from a
//! final DCM at rest over the last waypoint, then smoothed with cubic splines around each
//! contact change so the reference VRP is continuous (Figure 13 right).
//!
//! With a constant VRP `r` over a segment, the DCM obeys `xi_dot = omega (xi - r)` (eq 6), so
//! `xi(t) = e^(omega (t - T)) (xi(T) - r) + r` (eqs 7-8). A spline of half-width `h` replaces the
//! plan on `[t_b - h, t_b + h]` around a boundary `t_b` by the cubic Hermite curve matching the
//! plan's DCM and DCM velocity at both ends; inside it the VRP is `xi - xi_dot / omega`, which
//! equals the segment VRPs at the ends: the VRP no longer jumps.

use nalgebra::Vector3;
use serde::Deserialize;

/// DCM planning parameters (`[dcm]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DcmConfig {
    /// Height of the VRP above the CoP, the LIP height `delta_z` of `omega = sqrt(g / delta_z)`, m.
    /// Default 0.6: LLAMA's nominal CoM height over its feet.
    pub vrp_height_m: f64,
    /// Gravity, m/s^2.
    pub gravity_m_s2: f64,
    /// Length of the smoothing spline around each contact change, s. IHMC default 0.1.
    pub spline_duration_s: f64,
    /// Shorter splines (in short phases) are skipped, s. IHMC default 0.05.
    pub min_spline_duration_s: f64,
}

impl Default for DcmConfig {
    fn default() -> Self {
        Self { vrp_height_m: 0.6, gravity_m_s2: 9.81, spline_duration_s: 0.1, min_spline_duration_s: 0.05 }
    }
}

impl DcmConfig {
    /// The LIP time constant `omega = sqrt(g / delta_z)`, 1/s.
    pub fn omega(&self) -> f64 {
        (self.gravity_m_s2 / self.vrp_height_m).sqrt()
    }
}

/// One constant-VRP segment of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcmSegment {
    /// Start, s.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
    /// The VRP, world frame, m.
    pub vrp_world: Vector3<f64>,
    /// The DCM at the end of the segment, m.
    pub dcm_end_world: Vector3<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Spline {
    t0: f64,
    t1: f64,
    p0: Vector3<f64>,
    v0: Vector3<f64>,
    p1: Vector3<f64>,
    v1: Vector3<f64>,
}

impl Spline {
    fn eval(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let d = self.t1 - self.t0;
        let s = ((t - self.t0) / d).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10, h01, h11) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
        let (d00, d10, d01, d11) = (6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, -6.0 * s2 + 6.0 * s, 3.0 * s2 - 2.0 * s);
        let p = self.p0 * h00 + self.v0 * (h10 * d) + self.p1 * h01 + self.v1 * (h11 * d);
        let v = (self.p0 * d00 + self.p1 * d01) / d + self.v0 * d10 + self.v1 * d11;
        (p, v)
    }
}

/// The reference at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcmReference {
    /// Reference DCM, world frame, m.
    pub dcm_world: Vector3<f64>,
    /// Its rate, m/s.
    pub dcm_velocity_world: Vector3<f64>,
    /// Reference VRP, world frame, m.
    pub vrp_world: Vector3<f64>,
}

/// Inputs that make no plan.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DcmPlanError {
    /// No waypoint given.
    #[error("a DCM plan needs at least one VRP waypoint")]
    Empty,
    /// Times that do not increase, or non-finite values.
    #[error("waypoint {index} is not finite or ends before it starts")]
    BadWaypoint {
        /// Waypoint index.
        index: usize,
    },
    /// More waypoints than the plan was sized for.
    #[error("more than {capacity} waypoints")]
    TooManyWaypoints {
        /// Capacity.
        capacity: usize,
    },
}

/// A DCM plan, sized once and recomputed in place (no allocation in the control loop).
#[derive(Debug, Clone)]
pub struct DcmPlan {
    omega: f64,
    segments: Vec<DcmSegment>,
    splines: Vec<Spline>,
    capacity: usize,
}

impl DcmPlan {
    /// A plan holding up to `capacity` segments.
    pub fn with_capacity(capacity: usize) -> Self {
        Self { omega: 1.0, segments: Vec::with_capacity(capacity), splines: Vec::with_capacity(capacity), capacity }
    }

    /// The segments of the last computation.
    pub fn segments(&self) -> &[DcmSegment] {
        &self.segments
    }

    /// Recomputes the plan for `waypoints`: `(start_s, end_s, cop_world)` per contact phase,
    /// consecutive, with the VRP `vrp_height_m` above each CoP.
    pub fn compute(&mut self, config: &DcmConfig, waypoints: &[(f64, f64, Vector3<f64>)]) -> Result<(), DcmPlanError> {
        if waypoints.is_empty() {
            return Err(DcmPlanError::Empty);
        }
        if waypoints.len() > self.capacity {
            return Err(DcmPlanError::TooManyWaypoints { capacity: self.capacity });
        }
        for (index, (s, e, c)) in waypoints.iter().enumerate() {
            if !(s.is_finite() && e.is_finite() && e > s && c.iter().all(|v| v.is_finite())) {
                return Err(DcmPlanError::BadWaypoint { index });
            }
        }
        self.omega = config.omega();
        self.segments.clear();
        self.splines.clear();
        let lift = Vector3::new(0.0, 0.0, config.vrp_height_m);
        for &(start_s, end_s, cop) in waypoints {
            self.segments.push(DcmSegment { start_s, end_s, vrp_world: cop + lift, dcm_end_world: Vector3::zeros() });
        }
        // Backwards (eq 8): the last segment ends at rest over its VRP; each segment ends where
        // the next begins.
        let mut dcm_end = self.segments[self.segments.len() - 1].vrp_world;
        for seg in self.segments.iter_mut().rev() {
            seg.dcm_end_world = dcm_end;
            dcm_end = (-self.omega * (seg.end_s - seg.start_s)).exp() * (seg.dcm_end_world - seg.vrp_world) + seg.vrp_world;
        }
        for j in 0..self.segments.len().saturating_sub(1) {
            let (a, b) = (self.segments[j], self.segments[j + 1]);
            let h = (0.5 * config.spline_duration_s).min(0.5 * (a.end_s - a.start_s)).min(0.5 * (b.end_s - b.start_s));
            if 2.0 * h < config.min_spline_duration_s {
                continue;
            }
            let (t0, t1) = (a.end_s - h, a.end_s + h);
            let (p0, v0) = self.segment_state(j, t0);
            let (p1, v1) = self.segment_state(j + 1, t1);
            self.splines.push(Spline { t0, t1, p0, v0, p1, v1 });
        }
        Ok(())
    }

    fn segment_state(&self, j: usize, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let s = &self.segments[j];
        let xi = (self.omega * (t - s.end_s)).exp() * (s.dcm_end_world - s.vrp_world) + s.vrp_world;
        (xi, self.omega * (xi - s.vrp_world))
    }

    /// The reference at time `t_s`; before the plan, its start state; after it, at rest.
    pub fn evaluate(&self, t_s: f64) -> DcmReference {
        let Some(last) = self.segments.last() else {
            return DcmReference { dcm_world: Vector3::zeros(), dcm_velocity_world: Vector3::zeros(), vrp_world: Vector3::zeros() };
        };
        if t_s >= last.end_s {
            return DcmReference { dcm_world: last.dcm_end_world, dcm_velocity_world: Vector3::zeros(), vrp_world: last.vrp_world };
        }
        if let Some(sp) = self.splines.iter().find(|s| t_s >= s.t0 && t_s < s.t1) {
            let (p, v) = sp.eval(t_s);
            return DcmReference { dcm_world: p, dcm_velocity_world: v, vrp_world: p - v / self.omega };
        }
        let t = t_s.max(self.segments[0].start_s);
        let j = self.segments.iter().position(|s| t < s.end_s).unwrap_or(self.segments.len() - 1);
        let (p, v) = self.segment_state(j, t);
        DcmReference { dcm_world: p, dcm_velocity_world: v, vrp_world: self.segments[j].vrp_world }
    }

    /// `omega` of the last computation, 1/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn waypoints() -> Vec<(f64, f64, Vector3<f64>)> {
        vec![
            (0.0, 0.3, Vector3::new(0.0, 0.0, 0.0)),
            (0.3, 0.6, Vector3::new(0.1, 0.05, 0.0)),
            (0.6, 0.9, Vector3::new(0.2, -0.05, 0.0)),
            (0.9, 1.5, Vector3::new(0.3, 0.0, 0.0)),
        ]
    }

    fn plan(spline_s: f64) -> DcmPlan {
        let mut p = DcmPlan::with_capacity(8);
        p.compute(&DcmConfig { spline_duration_s: spline_s, ..Default::default() }, &waypoints()).unwrap();
        p
    }

    #[test]
    fn the_plan_ends_at_rest_over_the_last_vrp_and_obeys_the_dcm_dynamics() {
        let p = plan(0.0);
        let end = p.evaluate(2.0);
        assert!((end.dcm_world - Vector3::new(0.3, 0.0, 0.6)).norm() < 1e-12);
        let w = p.omega();
        for k in 0..140 {
            let t = 0.005 + k as f64 * 0.01;
            let r = p.evaluate(t);
            assert!((r.dcm_velocity_world - w * (r.dcm_world - r.vrp_world)).norm() < 1e-12, "eq 6 at {t}");
            let h = 1e-6;
            let fd = (p.evaluate(t + h).dcm_world - p.evaluate(t - h).dcm_world) / (2.0 * h);
            if (t - 0.3).abs() > 2e-6 && (t - 0.6).abs() > 2e-6 && (t - 0.9).abs() > 2e-6 {
                assert!((fd - r.dcm_velocity_world).norm() < 1e-6, "velocity at {t}");
            }
        }
    }

    #[test]
    fn the_dcm_is_continuous_at_contact_changes_and_the_vrp_jumps_without_splines() {
        let p = plan(0.0);
        for tb in [0.3, 0.6, 0.9] {
            let (a, b) = (p.evaluate(tb - 1e-9), p.evaluate(tb + 1e-9));
            assert!((a.dcm_world - b.dcm_world).norm() < 1e-6);
            assert!((a.vrp_world - b.vrp_world).norm() > 0.05, "the constant-VRP plan jumps at {tb}");
        }
    }

    #[test]
    fn splines_make_the_vrp_continuous_and_keep_the_dcm_smooth() {
        let p = plan(0.1);
        for tb in [0.3, 0.6, 0.9] {
            let (a, b) = (p.evaluate(tb - 1e-9), p.evaluate(tb + 1e-9));
            assert!((a.vrp_world - b.vrp_world).norm() < 1e-6, "VRP continuous at {tb}");
            for edge in [tb - 0.05, tb + 0.05] {
                let (a, b) = (p.evaluate(edge - 1e-9), p.evaluate(edge + 1e-9));
                assert!((a.dcm_world - b.dcm_world).norm() < 1e-6 && (a.dcm_velocity_world - b.dcm_velocity_world).norm() < 1e-5, "C1 at spline edge {edge}");
                assert!((a.vrp_world - b.vrp_world).norm() < 1e-5, "VRP continuous at spline edge {edge}");
            }
        }
    }

    #[test]
    fn bad_waypoints_are_refused() {
        let mut p = DcmPlan::with_capacity(2);
        assert_eq!(p.compute(&DcmConfig::default(), &[]), Err(DcmPlanError::Empty));
        let bad = [(0.0, 0.3, Vector3::zeros()), (0.3, 0.2, Vector3::zeros())];
        assert_eq!(p.compute(&DcmConfig::default(), &bad), Err(DcmPlanError::BadWaypoint { index: 1 }));
        assert_eq!(p.compute(&DcmConfig::default(), &waypoints()), Err(DcmPlanError::TooManyWaypoints { capacity: 2 }));
    }
}
