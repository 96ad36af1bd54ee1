//! State estimation from what a real robot gives: IMU orientation, rate and specific force,
//! and joint positions and velocities (never ground truth).
//!
//! Orientation is the IMU's. Base velocity and position come from a complementary filter: the
//! IMU's acceleration (specific force rotated to world, plus gravity) predicts, and the stance
//! legs' kinematics correct. A foot in contact does not move, so the base's velocity is minus
//! the foot's velocity relative to the base (`omega x r + R J qd`); and each stance foot keeps
//! the world position it touched down at (its anchor), so the base sits at the anchor minus the
//! foot's offset. The filter gains are first-order time constants: the kinematics dominate at
//! low frequency, the IMU through impacts. The stance feet's velocities are averaged weighted by
//! the load each bears: measured in closed loop, feet weighted equally put 0.1 m/s errors into
//! the estimate at every touchdown and lift-off of a pushed trot (a landing foot still moves,
//! a lifting one already does), about 3 cm of DCM error each time. Leg order is by quadrant; feet are the robot config's
//! foot frames in that order.
//!
//! A foot is a sphere (the robot's, [`cairn_robots::foot_sphere`]) and rolls while it stands:
//! the leg pitches over it, its centre moves `r` times the angle, and the foot frame, a point
//! on the sphere, moves with it. The stance foot's own world velocity is therefore
//! `omega_foot x (r n - d)` (`d` from the foot frame to the centre, `n` the ground's normal,
//! taken as world z), not zero, and each anchor follows it. Taking the foot frame as fixed,
//! measured through the process chain, put the estimate 1 % of the distance walked behind the
//! robot (LLAMA's 0.025 m feet), which misplaced footholds on terrain mapped earlier by up to
//! 3 cm after 1.5 m, and the stepping-stone walks fell off the far edges of stones 3-5 m in.
//! The kinematic velocity stays the planted frames': with the rolling term in it too, a foot
//! flagged in contact while it still bounced or pivoted turned swing-rate shin rotation into
//! 0.3-0.6 m/s of error, and the gym-platform demo fell more often. A robot that gives no
//! sphere has point feet.
//!
//! Leg odometry alone drifts vertically: a foot is anchored while it still compresses under
//! the load it takes on (a few millimetres on LLAMA's feet in the simulator), and each new
//! anchor is measured through the previous ones, so the error adds up step after step (the
//! estimated ground climbed 2 cm per 6 s of ambling, and the touchdowns came 50 ms early
//! against the plan). When a foot lands from a planned step, its anchor's height is therefore
//! pulled towards the height the plan gave for that foothold (`plan_height_weight`): the plan's
//! terrain is an absolute height reference, odometry only a relative one. Horizontally the
//! anchors stay pure odometry: step adjustment moves feet off their planned positions on
//! purpose.

use cairn_robots::config::Robot;
use cairn_robots::foot_sphere::foot_sphere;
use cairn_robots::forward_kinematics::{forward_kinematics_velocity, update_frame_placements};
use cairn_robots::jacobian::frame_velocity;
use cairn_robots::{Data, DynamicsInputError, Model, ReferenceFrame};
use cairn_robots::model::quaternion_xyzw;
use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::contact::LEGS;

/// Estimator time constants (`[estimator]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Time constant pulling the velocity to the legs' kinematic velocity, s. Default 0.02.
    pub velocity_time_constant_s: f64,
    /// Time constant pulling the position to the stance feet's anchors, s. Default 0.1.
    pub position_time_constant_s: f64,
    /// Gravity, m/s^2 (world z down).
    pub gravity_m_s2: f64,
    /// Time after touchdown during which a new stance foot's anchor keeps following the leg
    /// odometry of the settled feet, s. Default 0.05: a touchdown is detected while the foot
    /// still moves down a few millimetres (touchdown speed, compliance); anchoring at the first
    /// instant would stack those millimetres step after step.
    pub anchor_settle_s: f64,
    /// Weight of the plan's foothold height in a new anchor's height, 0 to 1 (0: odometry only,
    /// 1: the plan's height). Cairn: 1. Measured in closed loop (tests/tests/
    /// lockstep/controller_closed_loop.rs): with 0 the amble at 0.25 m/s fell after 3.2-3.7 m; 0.2, 0.5
    /// and 1 all walk it (DCM RMS 22, 14 and 13 mm) and all recover the lateral pushes, with
    /// 1 giving the same peak DCM error on every seed. A weight `w` bounds the drift at
    /// `(1 - w) / w` times the per-step error instead of letting it grow; a foothold whose
    /// planned height is wrong by `e` moves the estimate by `w e` divided among the stance feet,
    /// so on terrain mapped less well than the simulator's a smaller weight may serve better.
    pub plan_height_weight: f64,
    /// Least weight a stance foot's velocity gets, in newtons of load, N. Cairn: 1: feet that
    /// bear nothing still count, equally, when none bears anything.
    pub velocity_load_floor_n: f64,
    /// Scale of a stance foot's disagreement with the IMU's prediction at which its velocity
    /// counts half, m/s (a Cauchy weight, `1 / (1 + (e / scale)^2)` on top of the load's); 0
    /// turns it off. Cairn: 0.2. A foot flagged in contact that still slides or bounces (a hard
    /// landing on a block) gives a base velocity off by 1-1.5 m/s for a few ticks, and at the
    /// 20 ms velocity time constant the estimate followed it: a 0.4 m lateral DCM error in
    /// 40 ms, a step adjustment and a sped-up swing that threw the robot at the end of the
    /// stepping stones. Feet that agree with each other keep their weights relative to each
    /// other however far the prediction is off.
    pub velocity_outlier_scale_m_s: f64,
    /// Where the world frame puts the robot when the estimator first starts: the base's x and
    /// y, and the mean height of the stance feet (their frames: the lowest point of each foot),
    /// world, m. Default `[0, 0, 0]`: the base over the origin, the feet on the plane z = 0 (a
    /// robot with no map). A launch on a known course or map sets the robot's place on it, so
    /// the plans made on that terrain, the simulator's course and the estimate share one frame.
    /// The world yaw is the IMU's.
    pub start_position_world_m: [f64; 3],
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self { velocity_time_constant_s: 0.02, position_time_constant_s: 0.1, gravity_m_s2: 9.81, anchor_settle_s: 0.05, plan_height_weight: 1.0, velocity_load_floor_n: 1.0, velocity_outlier_scale_m_s: 0.2, start_position_world_m: [0.0; 3] }
    }
}

/// One tick's measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorInput<'a> {
    /// IMU orientation of the base in world, quaternion x, y, z, w (IMU frame = base frame).
    pub orientation_world_xyzw: [f64; 4],
    /// Angular velocity in the base frame, rad/s.
    pub angular_velocity_body_rad_s: Vector3<f64>,
    /// Specific force in the base frame, m/s^2.
    pub linear_acceleration_body_m_s2: Vector3<f64>,
    /// Joint positions in the model's joint order, rad.
    pub q_joints: &'a [f64],
    /// Joint velocities in the model's joint order, rad/s.
    pub qd_joints: &'a [f64],
    /// Which feet are in contact (from contact detection).
    pub contact: [bool; LEGS],
    /// The planned height of each stance foot's foothold, world z, m, when the foot landed from
    /// a planned step (`None`: no plan for it, e.g. the feet it stood up on).
    pub planned_height_m: [Option<f64>; LEGS],
    /// Vertical force each foot bears, world z, from the sensed joint torques, N.
    pub foot_force_z_n: [f64; LEGS],
}

/// The estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorState {
    /// Base position, world, m.
    pub base_position_world_m: Vector3<f64>,
    /// Base orientation in world.
    pub base_orientation_world: UnitQuaternion<f64>,
    /// Base linear velocity, world axes, m/s.
    pub base_velocity_world_m_s: Vector3<f64>,
    /// Base angular velocity, base frame, rad/s.
    pub base_angular_velocity_body_rad_s: Vector3<f64>,
    /// Foot positions, world, m.
    pub foot_position_world_m: [Vector3<f64>; LEGS],
}

/// Estimating failed: the inputs do not fit the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorUpdateError {
    /// Joint vectors of the wrong length, or non-finite values.
    #[error(transparent)]
    Model(#[from] DynamicsInputError),
    /// The IMU quaternion is not a rotation.
    #[error("IMU orientation {0:?} is not a unit quaternion")]
    BadOrientation([f64; 4]),
}

/// The Cauchy weight of a stance foot whose base velocity is `disagreement` off the IMU's
/// prediction (`velocity_outlier_scale_m_s`; 1 when the scale is 0).
fn outlier_weight(scale_m_s: f64, disagreement: Vector3<f64>) -> f64 {
    if scale_m_s > 0.0 {
        1.0 / (1.0 + disagreement.norm_squared() / (scale_m_s * scale_m_s))
    } else {
        1.0
    }
}

/// One vector per foot, by quadrant.
type PerFoot = [Vector3<f64>; LEGS];

/// The legs' kinematics at the measured joint state, the base placed at the origin, world axes.
struct Legs {
    /// Foot frame offsets from the base, m.
    offset: PerFoot,
    /// Their velocities relative to the base, m/s.
    velocity: PerFoot,
    /// Each foot frame's own velocity were the foot standing (rolling on its sphere), m/s.
    rolling: PerFoot,
    /// Height of each foot frame over its sphere's lowest point, the contact, m.
    above_contact_m: [f64; LEGS],
}

/// A running sum of vectors and their count.
#[derive(Debug, Clone, Copy, Default)]
struct Vec3Sum {
    sum: Vector3<f64>,
    count: usize,
}

impl Vec3Sum {
    fn add(self, v: Vector3<f64>) -> Self {
        Self { sum: self.sum + v, count: self.count + 1 }
    }

    fn mean(self) -> Option<Vector3<f64>> {
        (self.count > 0).then(|| self.sum / self.count as f64)
    }
}

/// A foot's sphere as leg odometry rolls it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingFoot {
    /// From the foot frame to the sphere's centre, in the foot frame's axes, m.
    pub frame_to_centre_m: Vector3<f64>,
    /// Radius, m.
    pub radius_m: f64,
}

impl RollingFoot {
    /// The spheres of `robot`'s feet (by quadrant: the config's foot order), `None` for a foot
    /// it gives none.
    pub fn of_robot(robot: &Robot) -> [Option<RollingFoot>; LEGS] {
        std::array::from_fn(|k| {
            let frame = &robot.model.frames[*robot.foot_frames.get(k)?];
            let sphere = foot_sphere(robot, k)?;
            let at = &frame.body_X_frame;
            Some(RollingFoot { frame_to_centre_m: at.rotation.transpose() * (sphere.centre_body_m - at.translation), radius_m: sphere.radius_m })
        })
    }
}

/// The complementary-filter estimator; owns its configuration buffers, and is lent the
/// kinematics buffers (`Data`) by its caller, which may share them with other computations
/// (nothing is kept in them between updates).
#[derive(Debug, Clone)]
pub struct Estimator {
    feet: [usize; LEGS],
    rolling: [Option<RollingFoot>; LEGS],
    q: Vec<f64>,
    v: Vec<f64>,
    state: Option<EstimatorState>,
    /// Where a restarted estimate begins: the base x, y and the feet's mean height of the last
    /// estimate before [`Estimator::reset`] (none before the first estimate: the config's start).
    resume_world_m: Option<Vector3<f64>>,
    anchors: [Option<Vector3<f64>>; LEGS],
    /// Time each anchor has held, s.
    anchor_age_s: [f64; LEGS],
}

impl Estimator {
    /// An estimator for `model` with the foot frames `foot_frames` and their spheres `rolling`
    /// (by quadrant; `None`: a point foot).
    pub fn new(model: &Model, foot_frames: [usize; LEGS], rolling: [Option<RollingFoot>; LEGS]) -> Self {
        Self { feet: foot_frames, rolling, q: vec![0.0; model.nq], v: vec![0.0; model.nv], state: None, resume_world_m: None, anchors: [None; LEGS], anchor_age_s: [0.0; LEGS] }
    }

    /// Forgets the estimate and the stance anchors: the next update starts afresh with the
    /// base where the last estimate had it and the stance feet at the last estimate's mean foot
    /// height (the robot sat down and stands up where it was); before any estimate, at
    /// `start_position_world_m`.
    pub fn reset(&mut self) {
        if let Some(s) = &self.state {
            let feet_z = s.foot_position_world_m.iter().map(|f| f.z).sum::<f64>() / LEGS as f64;
            self.resume_world_m = Some(Vector3::new(s.base_position_world_m.x, s.base_position_world_m.y, feet_z));
        }
        self.state = None;
        self.anchors = [None; LEGS];
    }

    /// Places the estimate on a map without motion: the base over world `base_xy_m` and the
    /// stance feet's mean height at `feet_height_m`, moving the base, the feet and their anchors
    /// together; returns how far the estimate moved. Before any estimate (or after a reset), the
    /// next estimate starts there instead, and nothing moved yet.
    pub fn place(&mut self, base_xy_m: [f64; 2], feet_height_m: f64) -> Vector3<f64> {
        let Some(s) = &mut self.state else {
            self.resume_world_m = Some(Vector3::new(base_xy_m[0], base_xy_m[1], feet_height_m));
            return Vector3::zeros();
        };
        let feet_z = s.foot_position_world_m.iter().map(|f| f.z).sum::<f64>() / LEGS as f64;
        let delta = Vector3::new(base_xy_m[0] - s.base_position_world_m.x, base_xy_m[1] - s.base_position_world_m.y, feet_height_m - feet_z);
        s.base_position_world_m += delta;
        for f in &mut s.foot_position_world_m {
            *f += delta;
        }
        for a in self.anchors.iter_mut().flatten() {
            *a += delta;
        }
        delta
    }

    /// The last estimate.
    pub fn state(&self) -> Option<&EstimatorState> {
        self.state.as_ref()
    }

    /// The legs' kinematics at the measured joint state.
    fn legs(&mut self, model: &Model, data: &mut Data, orientation: &UnitQuaternion<f64>, i: &EstimatorInput) -> Result<Legs, DynamicsInputError> {
        self.q[..3].fill(0.0);
        // A quaternion's coordinates are stored x, y, z, w.
        self.q[3..7].copy_from_slice(orientation.quaternion().coords.as_slice());
        let n = self.q.len() - 7;
        if i.q_joints.len() != n || i.qd_joints.len() != n {
            let got = if i.q_joints.len() != n { i.q_joints.len() } else { i.qd_joints.len() };
            return Err(DynamicsInputError::WrongLength { argument: "q_joints or qd_joints", expected: n, got });
        }
        self.q[7..].copy_from_slice(i.q_joints);
        self.v[..3].fill(0.0);
        self.v[3..6].copy_from_slice(i.angular_velocity_body_rad_s.as_slice());
        self.v[6..].copy_from_slice(i.qd_joints);
        forward_kinematics_velocity(model, data, &self.q, &self.v)?;
        update_frame_placements(model, data);
        let mut legs = Legs { offset: [Vector3::zeros(); LEGS], velocity: [Vector3::zeros(); LEGS], rolling: [Vector3::zeros(); LEGS], above_contact_m: [0.0; LEGS] };
        for leg in 0..LEGS {
            let placement = &data.world_X_frame[self.feet[leg]];
            legs.offset[leg] = placement.translation;
            let velocity = frame_velocity(model, data, self.feet[leg], ReferenceFrame::LocalWorldAligned)?;
            legs.velocity[leg] = velocity.linear;
            if let Some(f) = &self.rolling[leg] {
                // From the contact (the sphere's lowest point) to the foot frame.
                let contact_to_frame = Vector3::z() * f.radius_m - placement.rotation * f.frame_to_centre_m;
                // The base's angular velocity is in `v`, so this is the foot's in the world.
                legs.rolling[leg] = velocity.angular.cross(&contact_to_frame);
                legs.above_contact_m[leg] = contact_to_frame.z;
            }
        }
        Ok(legs)
    }

    /// Anchors new stance feet and rolls the settled ones (module docs); `base_world_m` is the
    /// predicted base position, used when no foot has settled.
    fn move_anchors(&mut self, config: &EstimatorConfig, dt_s: f64, i: &EstimatorInput, legs: &Legs, base_world_m: Vector3<f64>) {
        let Legs { offset: r, rolling, above_contact_m, .. } = legs;
        // New stance feet are anchored through the settled legs (leg odometry), not through the
        // filtered base position: anchoring on the filter would bake its lag into every new
        // foothold, and the estimate would walk away from the ground step by step. A settling
        // anchor follows the settled feet until it has held `anchor_settle_s`.
        let settled = |l: usize, anchors: &[Option<Vector3<f64>>; LEGS], age: &[f64; LEGS]| i.contact[l] && anchors[l].is_some() && age[l] >= config.anchor_settle_s;
        let mut held = Vec3Sum::default();
        for (l, offset) in r.iter().enumerate() {
            if settled(l, &self.anchors, &self.anchor_age_s) {
                held = held.add(self.anchors[l].unwrap_or_default() - offset);
            }
        }
        let through = held.mean().unwrap_or(base_world_m);
        for leg in 0..LEGS {
            if !i.contact[leg] {
                self.anchors[leg] = None;
                self.anchor_age_s[leg] = 0.0;
            } else if self.anchors[leg].is_none() || (held.count > 0 && self.anchor_age_s[leg] < config.anchor_settle_s) {
                let mut anchor = through + r[leg];
                if let Some(z) = i.planned_height_m[leg] {
                    // The plan gives the contact's height; the anchor is the foot frame's.
                    anchor.z += (z + above_contact_m[leg] - anchor.z) * config.plan_height_weight;
                }
                self.anchors[leg] = Some(anchor);
                self.anchor_age_s[leg] += dt_s;
            } else {
                if let Some(a) = &mut self.anchors[leg] {
                    *a += rolling[leg] * dt_s;
                }
                self.anchor_age_s[leg] += dt_s;
            }
        }
    }

    /// One tick of `dt_s`, computing the legs' kinematics in `data`.
    // Per-leg loops index the offsets, anchors and contacts together.
    #[allow(clippy::needless_range_loop)]
    pub fn update(&mut self, model: &Model, data: &mut Data, config: &EstimatorConfig, dt_s: f64, i: &EstimatorInput) -> Result<EstimatorState, EstimatorUpdateError> {
        let [x, y, z, w] = i.orientation_world_xyzw;
        let norm = (x * x + y * y + z * z + w * w).sqrt();
        if !(norm.is_finite() && (norm - 1.0).abs() < 1e-3) {
            return Err(EstimatorUpdateError::BadOrientation(i.orientation_world_xyzw));
        }
        let orientation = quaternion_xyzw(i.orientation_world_xyzw);
        let legs_now = self.legs(model, data, &orientation, i)?;
        let (r, rd) = (legs_now.offset, legs_now.velocity);
        let stance: usize = i.contact.iter().filter(|&&c| c).count();
        let mut s = match self.state {
            Some(s) => s,
            None => {
                // Start with the base over the start position and the stance feet at its height.
                let depth = if stance > 0 { (0..LEGS).filter(|&l| i.contact[l]).map(|l| r[l].z).sum::<f64>() / stance as f64 } else { 0.0 };
                let start = self.resume_world_m.unwrap_or_else(|| Vector3::from(config.start_position_world_m));
                EstimatorState {
                    base_position_world_m: Vector3::new(start.x, start.y, start.z - depth),
                    base_orientation_world: orientation,
                    base_velocity_world_m_s: Vector3::zeros(),
                    base_angular_velocity_body_rad_s: i.angular_velocity_body_rad_s,
                    foot_position_world_m: [Vector3::zeros(); LEGS],
                }
            }
        };
        // Predict with the IMU.
        let accel_world = orientation * i.linear_acceleration_body_m_s2 - Vector3::new(0.0, 0.0, config.gravity_m_s2);
        s.base_velocity_world_m_s += accel_world * dt_s;
        s.base_position_world_m += s.base_velocity_world_m_s * dt_s;
        // Correct with the stance legs.
        self.move_anchors(config, dt_s, i, &legs_now, s.base_position_world_m);
        if stance > 0 {
            let gain = |tau: f64| 1.0 - (-dt_s / tau.max(1e-9)).exp();
            // Weighted by load: a foot that has just landed (still moving down, settling) or is
            // about to lift (unloading, starting to move) bears little of the weight.
            let (mut v_kin, mut total) = (Vector3::zeros(), 0.0);
            for l in (0..LEGS).filter(|&l| i.contact[l]) {
                let w = i.foot_force_z_n[l].max(config.velocity_load_floor_n) * outlier_weight(config.velocity_outlier_scale_m_s, -rd[l] - s.base_velocity_world_m_s);
                v_kin -= rd[l] * w;
                total += w;
            }
            let v_kin = v_kin / total;
            s.base_velocity_world_m_s += (v_kin - s.base_velocity_world_m_s) * gain(config.velocity_time_constant_s);
            let p_kin = (0..LEGS).filter_map(|l| self.anchors[l].map(|a| a - r[l])).sum::<Vector3<f64>>() / stance as f64;
            s.base_position_world_m += (p_kin - s.base_position_world_m) * gain(config.position_time_constant_s);
        }
        s.base_orientation_world = orientation;
        s.base_angular_velocity_body_rad_s = i.angular_velocity_body_rad_s;
        for leg in 0..LEGS {
            s.foot_position_world_m[leg] = s.base_position_world_m + r[leg];
        }
        self.state = Some(s);
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_robots::config::{load_robot, Robot};

    fn llama() -> (Robot, Vec<f64>) {
        let robot = load_robot(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml"), None).unwrap();
        let stance = &robot.config.nominal_stance.joint_positions_rad;
        let q: Vec<f64> = robot.model.joint_names().iter().map(|n| stance.get(*n).copied().unwrap_or(0.0)).collect();
        (robot, q)
    }

    fn feet(robot: &Robot) -> [usize; LEGS] {
        [robot.foot_frames[0], robot.foot_frames[1], robot.foot_frames[2], robot.foot_frames[3]]
    }

    fn input<'a>(q: &'a [f64], qd: &'a [f64], accel: Vector3<f64>) -> EstimatorInput<'a> {
        EstimatorInput {
            orientation_world_xyzw: [0.0, 0.0, 0.0, 1.0],
            angular_velocity_body_rad_s: Vector3::zeros(),
            linear_acceleration_body_m_s2: accel,
            q_joints: q,
            qd_joints: qd,
            contact: [true; LEGS],
            planned_height_m: [None; LEGS],
            foot_force_z_n: [200.0; LEGS],
        }
    }

    #[test]
    fn a_robot_standing_still_stays_put_at_its_stance_height() {
        let (robot, q) = llama();
        let qd = vec![0.0; q.len()];
        let mut e = Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot));
        let mut data = Data::new(&robot.model);
        let cfg = EstimatorConfig::default();
        let mut s = None;
        for _ in 0..2000 {
            s = Some(e.update(&robot.model, &mut data, &cfg, 0.001, &input(&q, &qd, Vector3::new(0.0, 0.0, 9.81))).unwrap());
        }
        let s = s.unwrap();
        assert!((s.base_position_world_m.z - robot.config.nominal_stance.base_height_m).abs() < 1e-3, "{}", s.base_position_world_m);
        assert!(s.base_position_world_m.xy().norm() < 1e-9 && s.base_velocity_world_m_s.norm() < 1e-9);
        assert!(s.foot_position_world_m.iter().all(|f| f.z.abs() < 1e-3));
    }

    #[test]
    fn an_accelerometer_bias_is_held_in_check_by_the_stance_legs() {
        let (robot, q) = llama();
        let qd = vec![0.0; q.len()];
        let mut e = Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot));
        let mut data = Data::new(&robot.model);
        let cfg = EstimatorConfig::default();
        let mut s = None;
        // 0.2 m/s^2 of forward bias for 10 s would integrate to 10 m of drift on its own.
        for _ in 0..10_000 {
            s = Some(e.update(&robot.model, &mut data, &cfg, 0.001, &input(&q, &qd, Vector3::new(0.2, 0.0, 9.81))).unwrap());
        }
        let s = s.unwrap();
        assert!(s.base_velocity_world_m_s.x.abs() < 0.01, "{}", s.base_velocity_world_m_s);
        assert!(s.base_position_world_m.x.abs() < 0.01, "{}", s.base_position_world_m);
    }

    #[test]
    fn the_leg_kinematics_give_the_base_velocity_when_the_feet_are_planted() {
        // Joint velocities that move every foot backwards relative to the base mean the base moves
        // forwards over planted feet: the estimate follows without any IMU acceleration.
        // Point feet: a planted foot does not move at all.
        let (robot, q) = llama();
        let mut e = Estimator::new(&robot.model, feet(&robot), [None; LEGS]);
        let mut data = Data::new(&robot.model);
        let cfg = EstimatorConfig::default();
        let names = robot.model.joint_names();
        let qd: Vec<f64> = names.iter().map(|n| if n.ends_with("hip_pitch") { 0.3 } else { 0.0 }).collect();
        let s = (0..200).map(|_| e.update(&robot.model, &mut data, &cfg, 0.001, &input(&q, &qd, Vector3::new(0.0, 0.0, 9.81))).unwrap()).last().unwrap();
        // Each foot's velocity relative to the base, from the same kinematics, negated.
        let rd = e.legs(&robot.model, &mut data, &UnitQuaternion::identity(), &input(&q, &qd, Vector3::zeros())).unwrap().velocity;
        let expected = -(rd.iter().sum::<Vector3<f64>>() / 4.0);
        assert!(expected.norm() > 0.05, "the test moves the feet: {expected}");
        assert!((s.base_velocity_world_m_s - expected).norm() < 1e-3, "{} vs {expected}", s.base_velocity_world_m_s);
    }

    /// The sphere centre's velocity and the shin's angular velocity (world) of foot `leg` with
    /// the base at the origin moving at `base_m_s` and the joints at `qd`.
    fn centre_motion(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64], base_m_s: Vector3<f64>, leg: usize) -> (Vector3<f64>, Vector3<f64>) {
        let qf: Vec<f64> = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0].iter().chain(q).copied().collect();
        let v: Vec<f64> = base_m_s.iter().chain(&[0.0; 3]).chain(qd).copied().collect();
        forward_kinematics_velocity(&robot.model, data, &qf, &v).unwrap();
        update_frame_placements(&robot.model, data);
        let frame = feet(robot)[leg];
        let m = frame_velocity(&robot.model, data, frame, ReferenceFrame::LocalWorldAligned).unwrap();
        let d = data.world_X_frame[frame].rotation * RollingFoot::of_robot(robot)[leg].unwrap().frame_to_centre_m;
        (m.linear + m.angular.cross(&d), m.angular)
    }

    #[test]
    fn feet_rolling_on_their_spheres_move_their_anchors() {
        // The base moves forward at 0.3 m/s over four feet that roll without slipping: each
        // leg's hip pitch and knee rates are solved so that its sphere's centre moves forward
        // at `r omega_y` and not up. Taking the foot frames as planted is off by about `r
        // omega`; rolling them gives the base's velocity.
        let (robot, q) = llama();
        let mut data = Data::new(&robot.model);
        let names = robot.model.joint_names();
        let base = Vector3::new(0.3, 0.0, 0.0);
        let r = RollingFoot::of_robot(&robot)[0].unwrap().radius_m;
        let mut qd = vec![0.0; q.len()];
        let zero = vec![0.0; q.len()];
        for (leg, prefix) in ["fl", "fr", "hl", "hr"].into_iter().enumerate() {
            let hip = names.iter().position(|n| *n == format!("{prefix}_hip_pitch")).unwrap();
            let knee = names.iter().position(|n| *n == format!("{prefix}_knee")).unwrap();
            let unit = |j: usize, data: &mut Data| {
                let mut e = zero.clone();
                e[j] = 1.0;
                centre_motion(&robot, data, &q, &e, Vector3::zeros(), leg)
            };
            let ((ch, wh), (ck, wk)) = (unit(hip, &mut data), unit(knee, &mut data));
            let (c0, _) = centre_motion(&robot, &mut data, &q, &zero, base, leg);
            // x: c0 + ch h + ck k = r (wh h + wk k); z: c0 + ch h + ck k = 0.
            let m = nalgebra::Matrix2::new(ch.x - r * wh.y, ck.x - r * wk.y, ch.z, ck.z);
            let hk = m.lu().solve(&nalgebra::Vector2::new(-c0.x, -c0.z)).unwrap();
            qd[hip] = hk.x;
            qd[knee] = hk.y;
            let (c, w) = centre_motion(&robot, &mut data, &q, &qd, base, leg);
            assert!((c - Vector3::new(r * w.y, 0.0, 0.0)).norm() < 1e-12 && w.y.abs() > 0.1, "leg {leg} rolls: centre {c}, omega {w}");
        }
        let cfg = EstimatorConfig::default();
        let settle = |e: &mut Estimator, data: &mut Data| (0..200).map(|_| e.update(&robot.model, data, &cfg, 0.001, &input(&q, &qd, Vector3::new(0.0, 0.0, 9.81))).unwrap()).last().unwrap();
        // The velocity is the planted frames' (rolling there went wrong on bouncing feet, module
        // docs); the anchors roll, so the position follows the robot.
        let (mut rolled, mut planted) = (Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot)), Estimator::new(&robot.model, feet(&robot), [None; LEGS]));
        settle(&mut rolled, &mut data);
        settle(&mut planted, &mut data);
        let first = (rolled.anchors, planted.anchors);
        settle(&mut rolled, &mut data);
        settle(&mut planted, &mut data);
        for leg in 0..LEGS {
            let (r0, p0) = (first.0[leg].unwrap(), first.1[leg].unwrap());
            let (r1, p1) = (rolled.anchors[leg].unwrap(), planted.anchors[leg].unwrap());
            assert_eq!(p1, p0, "a planted foot frame stays");
            // Rolling without slipping: the frame moves at omega x (frame - contact), the
            // contact being the sphere's lowest point.
            let (_, w) = centre_motion(&robot, &mut data, &q, &qd, base, leg);
            let frame = feet(&robot)[leg];
            let centre_from_frame = data.world_X_frame[frame].rotation * RollingFoot::of_robot(&robot)[leg].unwrap().frame_to_centre_m;
            let expected = w.cross(&(Vector3::z() * r - centre_from_frame)) * 0.2;
            assert!((r1 - r0 - expected).norm() < 1e-3 * expected.norm().max(1e-6) + 1e-9 && expected.norm() > 1e-5, "leg {leg}: the rolled frame moved {} m, rolling says {expected}", r1 - r0);
        }
    }

    #[test]
    fn a_foot_landing_from_a_planned_step_is_anchored_part_way_to_the_planned_height() {
        let (robot, q) = llama();
        let qd = vec![0.0; q.len()];
        let run = |weight: f64| {
            let cfg = EstimatorConfig { plan_height_weight: weight, ..EstimatorConfig::default() };
            // Point feet: the foot frame is the contact the plan's height is for.
            let mut e = Estimator::new(&robot.model, feet(&robot), [None; LEGS]);
            let mut data = Data::new(&robot.model);
            let mut i = input(&q, &qd, Vector3::new(0.0, 0.0, 9.81));
            i.contact = [true, true, true, false];
            for _ in 0..500 {
                e.update(&robot.model, &mut data, &cfg, 0.001, &i).unwrap();
            }
            // Foot 3 lands where the plan put the ground 1 cm higher than odometry finds it.
            i.contact = [true; LEGS];
            i.planned_height_m[3] = Some(0.01);
            (0..2000).map(|_| e.update(&robot.model, &mut data, &cfg, 0.001, &i).unwrap()).last().unwrap()
        };
        let odometry = run(0.0);
        let half = run(0.5);
        // The anchor moves 5 mm up; the base, anchored by four feet, a quarter of that.
        let shift = half.base_position_world_m.z - odometry.base_position_world_m.z;
        assert!((shift - 0.00125).abs() < 1e-4, "base moved {shift} m");
        assert!((half.base_position_world_m.xy() - odometry.base_position_world_m.xy()).norm() < 1e-9, "only the height");
    }

    #[test]
    fn a_foot_bearing_no_load_does_not_move_the_velocity_estimate() {
        // Foot 3's leg moves while the other three carry the robot: its kinematic velocity is
        // not the base's (it is lifting off, or still settling).
        let (robot, q) = llama();
        let qd: Vec<f64> = robot.model.joint_names().iter().map(|n| if *n == "hr_hip_pitch" { 1.0 } else { 0.0 }).collect();
        // The load weighting alone (the outlier weighting is the next test's).
        let cfg = EstimatorConfig { velocity_outlier_scale_m_s: 0.0, ..EstimatorConfig::default() };
        let mut e = Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot));
        let mut data = Data::new(&robot.model);
        let mut i = input(&q, &qd, Vector3::new(0.0, 0.0, 9.81));
        i.foot_force_z_n = [240.0, 240.0, 240.0, 0.0];
        let s = (0..200).map(|_| e.update(&robot.model, &mut data, &cfg, 0.001, &i).unwrap()).last().unwrap();
        let rd = e.legs(&robot.model, &mut data, &UnitQuaternion::identity(), &i).unwrap().velocity;
        assert!(rd[3].norm() > 0.3, "the test moves foot 3: {}", rd[3]);
        let expected = -rd[3] / 721.0;
        assert!((s.base_velocity_world_m_s - expected).norm() < 1e-3, "{} vs {expected}", s.base_velocity_world_m_s);
    }

    #[test]
    fn a_loaded_foot_that_slides_counts_less_than_the_three_that_agree() {
        // Foot 3 bears its share but its leg moves (a foot flagged in contact that slides):
        // weighted by load alone it puts a quarter of its velocity into the estimate.
        let (robot, q) = llama();
        let qd: Vec<f64> = robot.model.joint_names().iter().map(|n| if *n == "hr_hip_pitch" { 1.0 } else { 0.0 }).collect();
        let mut i = input(&q, &qd, Vector3::new(0.0, 0.0, 9.81));
        i.foot_force_z_n = [240.0; LEGS];
        let run = |cfg: &EstimatorConfig| {
            let mut e = Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot));
            let mut data = Data::new(&robot.model);
            (0..200).map(|_| e.update(&robot.model, &mut data, cfg, 0.001, &i).unwrap()).last().unwrap().base_velocity_world_m_s.norm()
        };
        let plain = run(&EstimatorConfig { velocity_outlier_scale_m_s: 0.0, ..EstimatorConfig::default() });
        let robust = run(&EstimatorConfig::default());
        assert!(plain > 0.07, "a quarter of the sliding foot's velocity: {plain}");
        assert!(robust < 0.2 * plain, "the sliding foot is weighted down: {robust} against {plain}");
    }

    #[test]
    fn bad_inputs_are_refused() {
        let (robot, q) = llama();
        let qd = vec![0.0; q.len()];
        let mut e = Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot));
        let mut data = Data::new(&robot.model);
        let mut i = input(&q, &qd, Vector3::zeros());
        i.orientation_world_xyzw = [0.0, 0.0, 0.0, 2.0];
        assert!(matches!(e.update(&robot.model, &mut data, &EstimatorConfig::default(), 0.001, &i), Err(EstimatorUpdateError::BadOrientation(_))));
        let short = &q[..3];
        let i = input(short, short, Vector3::zeros());
        assert!(matches!(e.update(&robot.model, &mut data, &EstimatorConfig::default(), 0.001, &i), Err(EstimatorUpdateError::Model(_))));
    }

    /// Runs `ticks` standing updates of `e` and returns the last estimate.
    fn stand(e: &mut Estimator, robot: &Robot, q: &[f64], cfg: &EstimatorConfig, ticks: usize) -> EstimatorState {
        let qd = vec![0.0; q.len()];
        let mut data = Data::new(&robot.model);
        let mut s = None;
        for _ in 0..ticks {
            s = Some(e.update(&robot.model, &mut data, cfg, 0.001, &input(q, &qd, Vector3::new(0.0, 0.0, 9.81))).unwrap());
        }
        s.unwrap()
    }

    fn mean_foot_z(s: &EstimatorState) -> f64 {
        s.foot_position_world_m.iter().map(|f| f.z).sum::<f64>() / LEGS as f64
    }

    #[test]
    fn the_estimate_starts_at_the_configured_start_position() {
        let (robot, q) = llama();
        let cfg = EstimatorConfig { start_position_world_m: [2.0, -1.0, 0.3], ..EstimatorConfig::default() };
        let s = stand(&mut Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot)), &robot, &q, &cfg, 10);
        assert!((s.base_position_world_m.xy() - nalgebra::Vector2::new(2.0, -1.0)).norm() < 1e-9, "{}", s.base_position_world_m);
        assert!((mean_foot_z(&s) - 0.3).abs() < 1e-9, "{}", mean_foot_z(&s));
    }

    #[test]
    fn a_map_fix_moves_base_feet_and_anchors_together_and_survives_a_reset() {
        let (robot, q) = llama();
        let cfg = EstimatorConfig::default();
        let mut e = Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot));
        let before = stand(&mut e, &robot, &q, &cfg, 10);
        let moved = e.place([1.0, 2.0], 0.5);
        assert!((moved - (Vector3::new(1.0, 2.0, 0.5) - Vector3::new(before.base_position_world_m.x, before.base_position_world_m.y, mean_foot_z(&before)))).norm() < 1e-12);
        let after = stand(&mut e, &robot, &q, &cfg, 500);
        assert!((after.base_position_world_m - (before.base_position_world_m + moved)).norm() < 1e-6, "the anchors moved too: the estimate stays put");
        e.reset();
        let restarted = stand(&mut e, &robot, &q, &cfg, 10);
        assert!((restarted.base_position_world_m.xy() - after.base_position_world_m.xy()).norm() < 1e-6, "a reset resumes where the estimate was");
        assert!((mean_foot_z(&restarted) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn a_fix_before_the_first_estimate_is_where_it_starts() {
        let (robot, q) = llama();
        let mut e = Estimator::new(&robot.model, feet(&robot), RollingFoot::of_robot(&robot));
        assert_eq!(e.place([-3.0, 0.5], 0.1), Vector3::zeros());
        let s = stand(&mut e, &robot, &q, &EstimatorConfig::default(), 10);
        assert!((s.base_position_world_m.xy() - nalgebra::Vector2::new(-3.0, 0.5)).norm() < 1e-9 && (mean_foot_z(&s) - 0.1).abs() < 1e-9);
    }
}
