//! Reference CoP waypoints per contact phase (paper section 5.1.1, eqs 3-4, Figure 11).
//!
//! Each foot in contact carries `w_f = 0.5 / n_e` of the weight, `n_e` being the number of feet
//! in contact at its end (front or hind), so each end carries half; an end with no foot in
//! contact gives its half to the other. The weighted foot positions give the nominal CoP
//! (eq 4). Two tunable shifts follow, as the paper added on LLAMA: towards the middle of the
//! stance sideways (a fraction of the lateral distance from the feet's centroid, in the
//! heading frame), and towards the upcoming touchdown forwards (a fraction of its forward
//! distance); both are capped. Last, the CoP is kept `support_margin_m` inside the support
//! polygon (a segment for a trot's two feet).
//!
//! Shift semantics are Cairn's reading of the paper's prose; the factors default to IHMC's
//! published quadruped values (0.2 lateral, 0.2 forward, at most 0.1 m) and the margin to 0.04 m.

use nalgebra::{Vector2, Vector3};
use serde::Deserialize;

use crate::contact::{ContactPhase, LEGS};
use crate::polygon::ConvexPolygon;

/// CoP planning parameters (`[cop]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CopConfig {
    /// Distance the CoP is kept inside the support polygon, m. IHMC default 0.04.
    pub support_margin_m: f64,
    /// Fraction of the CoP's lateral offset from the contact feet's centroid removed. IHMC's
    /// stance-width CoP shift factor, 0.2.
    pub stance_width_cop_shift_factor: f64,
    /// Fraction of the forward distance to the next touchdown the CoP moves ahead. IHMC's
    /// step-length shift factor, 0.2.
    pub step_length_cop_shift_factor: f64,
    /// Largest shift either way, m. IHMC default 0.1.
    pub max_cop_shift_m: f64,
}

impl Default for CopConfig {
    fn default() -> Self {
        Self { support_margin_m: 0.04, stance_width_cop_shift_factor: 0.2, step_length_cop_shift_factor: 0.2, max_cop_shift_m: 0.1 }
    }
}

/// Front legs are 0 and 1, hind legs 2 and 3.
fn is_front(leg: usize) -> bool {
    leg < 2
}

/// The nominal CoP of eqs 3-4 for the feet in contact; `None` with no foot in contact.
pub fn nominal_cop(feet_world: &[Option<Vector3<f64>>; LEGS]) -> Option<Vector3<f64>> {
    let front = (0..LEGS).filter(|&l| is_front(l) && feet_world[l].is_some()).count();
    let hind = (0..LEGS).filter(|&l| !is_front(l) && feet_world[l].is_some()).count();
    if front + hind == 0 {
        return None;
    }
    let share = |n: usize, other: usize| if other == 0 { 1.0 / n as f64 } else { 0.5 / n as f64 };
    let mut cop = Vector3::zeros();
    for (leg, foot) in feet_world.iter().enumerate() {
        if let Some(p) = foot {
            let w = if is_front(leg) { share(front, hind) } else { share(hind, front) };
            cop += p * w;
        }
    }
    Some(cop)
}

/// The reference CoP of a phase: nominal, shifted, kept inside the support. `heading_rad` is
/// the plan's yaw (defines forward and lateral); `next_touchdown_world` the touchdown of the
/// next step to land after this phase, if any.
pub fn phase_cop(config: &CopConfig, phase: &ContactPhase, heading_rad: f64, next_touchdown_world: Option<Vector3<f64>>) -> Option<Vector3<f64>> {
    let nominal = nominal_cop(&phase.feet_world)?;
    let forward = Vector2::new(heading_rad.cos(), heading_rad.sin());
    let left = Vector2::new(-forward.y, forward.x);
    let mut feet = [Vector2::zeros(); LEGS];
    let mut n = 0;
    for p in phase.feet_world.iter().flatten() {
        feet[n] = p.xy();
        n += 1;
    }
    let centroid = feet[..n].iter().sum::<Vector2<f64>>() / n as f64;
    let mut cop = nominal.xy();
    let cap = |v: f64| v.clamp(-config.max_cop_shift_m, config.max_cop_shift_m);
    let lateral = (cop - centroid).dot(&left);
    cop -= left * cap(config.stance_width_cop_shift_factor * lateral);
    if let Some(next) = next_touchdown_world {
        let ahead = (next.xy() - cop).dot(&forward).max(0.0);
        cop += forward * cap(config.step_length_cop_shift_factor * ahead);
    }
    let support = ConvexPolygon::hull(&feet[..n]);
    let cop = support.project_inside(cop, config.support_margin_m);
    Some(Vector3::new(cop.x, cop.y, nominal.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feet() -> [Option<Vector3<f64>>; LEGS] {
        [Some(Vector3::new(0.5, 0.2, 0.0)), Some(Vector3::new(0.5, -0.2, 0.0)), Some(Vector3::new(-0.5, 0.2, 0.0)), Some(Vector3::new(-0.5, -0.2, 0.0))]
    }

    #[test]
    fn four_feet_give_the_centre_and_three_feet_weigh_the_lone_foot_as_a_whole_end() {
        assert!((nominal_cop(&feet()).unwrap() - Vector3::zeros()).norm() < 1e-12);
        let mut three = feet();
        three[0] = None; // front left swings: front right carries the front half alone
        let cop = nominal_cop(&three).unwrap();
        assert!((cop - Vector3::new(0.0, -0.1, 0.0)).norm() < 1e-12, "{cop}");
    }

    #[test]
    fn an_end_without_contact_gives_its_half_to_the_other() {
        let mut hind_only = feet();
        hind_only[0] = None;
        hind_only[1] = None;
        assert!((nominal_cop(&hind_only).unwrap() - Vector3::new(-0.5, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(nominal_cop(&[None; LEGS]), None);
    }

    #[test]
    fn the_phase_cop_shifts_towards_the_middle_and_the_next_step_and_stays_inside() {
        let mut three = feet();
        three[0] = None;
        let phase = ContactPhase { start_s: 0.0, end_s: 0.3, feet_world: three };
        let plain = phase_cop(&CopConfig { stance_width_cop_shift_factor: 0.0, step_length_cop_shift_factor: 0.0, ..Default::default() }, &phase, 0.0, None).unwrap();
        let shifted = phase_cop(&CopConfig::default(), &phase, 0.0, None).unwrap();
        assert!(shifted.y > plain.y, "moved towards the middle: {plain} -> {shifted}");
        let ahead = phase_cop(&CopConfig::default(), &phase, 0.0, Some(Vector3::new(0.8, 0.2, 0.0))).unwrap();
        assert!(ahead.x > shifted.x);
        let support = ConvexPolygon::hull(&[Vector2::new(0.5, -0.2), Vector2::new(-0.5, 0.2), Vector2::new(-0.5, -0.2)]);
        assert!(support.inner_distance(ahead.xy()) >= 0.04 - 1e-9);
    }

    #[test]
    fn a_trot_phase_cop_lies_on_the_diagonal() {
        let mut diag = feet();
        diag[1] = None;
        diag[2] = None;
        let cop = phase_cop(&CopConfig::default(), &ContactPhase { start_s: 0.0, end_s: 0.3, feet_world: diag }, 0.0, None).unwrap();
        // The diagonal from (0.5, 0.2) to (-0.5, -0.2): y = 0.4 x.
        assert!((cop.y - 0.4 * cop.x).abs() < 1e-12, "{cop}");
    }
}
