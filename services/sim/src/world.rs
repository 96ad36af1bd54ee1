//! The rapier3d world: terrain colliders from a course, and the robot as one reduced-coordinate
//! multibody with a free-floating base, built from the same URDF and TOML as `robots/`: one
//! rigid body per model body (fixed-joint links merged, as the dynamics see them), with its
//! mass properties and its colliders (chosen by [`crate::robot_shapes`]).
//!
//! Owns the mapping from the robot model (bodies, joints, feet) to rapier handles and degrees of
//! freedom, joint torques applied as equal and opposite body torques (rapier has no joint-torque
//! API: `+tau axis` on the child and `-tau axis` on the parent projects onto exactly `tau` on
//! that joint's coordinate), and the contact queries behind ground truth. It knows nothing of
//! buses, sensors or clocks.

use cairn_robots::collision::CollisionGeometry;
use cairn_robots::config::Robot;
use cairn_robots::model::JointKind;
use cairn_robots::inertia_check::zero_tolerance;
use cairn_robots::spatial::{Inertia, Se3};
use rapier3d_f64::prelude::*;
use rapier3d_f64::utils::OrthonormalBasis;
use rapier3d_f64::math::{Mat3, Pose, Rotation, Vector};

use crate::config::{PhysicsConfig, ShapesConfig};
use crate::course::Course;
use crate::robot_shapes::{body_shapes, foot_sphere};

/// Collision group of terrain colliders.
pub const TERRAIN: Group = Group::GROUP_1;
/// Collision group of the robot's colliders.
pub const ROBOT: Group = Group::GROUP_2;
/// Collision group of free objects (tests).
pub const OBJECT: Group = Group::GROUP_3;

/// Why the world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldBuildError {
    /// A joint type the simulator does not support.
    #[error("joint `{joint}` is {kind}: the simulator supports revolute and continuous joints")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its type.
        kind: &'static str,
    },
    /// A foot that is not below a thigh and a shin.
    #[error("foot `{foot}` is not on the third body of a leg (body, hip, thigh, shin)")]
    FootNotOnLeg {
        /// The foot.
        foot: String,
    },
    /// A height field that parry refused.
    #[error("height field {index}: {source}")]
    HeightField {
        /// Index in the course.
        index: usize,
        /// parry's reason.
        source: parry3d_f64::shape::TriMeshBuilderError,
    },
    /// A rock field whose rocks could not be made.
    #[error("rock_fields[{index}]: {source}")]
    Rocks {
        /// Index in the course.
        index: usize,
        /// Why.
        source: crate::rocks::RockFieldError,
    },
    /// A rock whose hull parry refused as a collider.
    #[error("rock_fields[{field}]: rock {rock}: no convex collider from its hull")]
    RockCollider {
        /// The field's index in the course.
        field: usize,
        /// The rock's index in the field.
        rock: usize,
    },
    /// More joints or feet than the samples carry.
    #[error("{what}: {got}, at most {max}")]
    TooMany {
        /// Joints or feet.
        what: &'static str,
        /// How many the robot has.
        got: usize,
        /// How many fit.
        max: usize,
    },
}

/// A nalgebra vector as rapier's.
pub fn vec3(v: &::nalgebra::Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// A placement `a_X_b` as rapier's pose of b in a.
pub fn pose_of(x: &Se3) -> Pose {
    let r = &x.rotation;
    let m = Mat3::from_cols(Vector::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]), Vector::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]), Vector::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]));
    Pose::from_parts(vec3(&x.translation), Rotation::from_mat3(&m).normalize())
}

/// Roll-pitch-yaw (fixed axes x, y, z) as a rotation.
pub fn rpy(r: [f64; 3]) -> Rotation {
    Rotation::from_rotation_z(r[2]) * Rotation::from_rotation_y(r[1]) * Rotation::from_rotation_x(r[0])
}

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// Rapier's integration parameters for `physics` at step `dt_s`. Contact recycling is off:
/// it keeps contact depths stale while a pair moves little, and ground truth reports them.
/// Friction is solved in the biased pass as well (see the measurement below).
pub fn integration_parameters(physics: &PhysicsConfig, dt_s: f64) -> IntegrationParameters {
    let mut p = IntegrationParameters { dt: dt_s, ..IntegrationParameters::default() };
    p.num_solver_iterations = physics.substeps as usize;
    p.contact_softness = SpringCoefficients::new(physics.contact_natural_frequency_hz, physics.contact_damping_ratio);
    p.static_contact_softness = p.contact_softness;
    p.contact_recycling = false;
    // Friction in the biased pass too: without it a standing robot's feet crept 0.45 mm in 6 s
    // (friction only cancels velocity, never the drift); with it, 7 um.
    p.friction_in_bias_pass = true;
    p
}

/// Adds the course's terrain as fixed colliders in the terrain group. Returns their handles.
pub fn add_terrain(world: &mut PhysicsWorld, course: &Course) -> Result<Vec<ColliderHandle>, WorldBuildError> {
    let terrain = |c: ColliderBuilder, friction: f64| {
        c.friction(friction).friction_combine_rule(CoefficientCombineRule::Min).collision_groups(groups(TERRAIN, ROBOT | OBJECT))
    };
    let mut out = Vec::new();
    if let Some(g) = &course.ground {
        // A slab 400 m wide: unbounded for any run, and thick enough that nothing tunnels.
        let c = terrain(ColliderBuilder::cuboid(200.0, 200.0, 0.5), g.friction).translation(Vector::new(0.0, 0.0, g.height_m - 0.5));
        out.push(world.colliders.insert(c));
    }
    for b in &course.boxes {
        let pose = Pose::from_parts(Vector::from(b.center_m), rpy(b.rpy_rad));
        let c = terrain(ColliderBuilder::cuboid(b.size_m[0] / 2.0, b.size_m[1] / 2.0, b.size_m[2] / 2.0), b.friction).position(pose);
        out.push(world.colliders.insert(c));
    }
    for r in &course.ramps {
        // A slab 0.2 m thick whose top face starts at the bottom edge and rises at the angle.
        let a = r.angle_deg.to_radians();
        let slope_len = r.length_m / a.cos();
        let thick = 0.2;
        let rot = Rotation::from_rotation_z(r.yaw_rad) * Rotation::from_rotation_y(-a);
        let centre_local = Vector::new(slope_len / 2.0, 0.0, -thick / 2.0);
        let pose = Pose::from_parts(Vector::from(r.bottom_center_m) + rot * centre_local, rot);
        let c = terrain(ColliderBuilder::cuboid(slope_len / 2.0, r.width_m / 2.0, thick / 2.0), r.friction).position(pose);
        out.push(world.colliders.insert(c));
    }
    for (index, h) in course.height_fields.iter().enumerate() {
        let (n, m) = (h.heights_m.len(), h.heights_m[0].len());
        let mut vertices = Vec::with_capacity(n * m);
        for (i, row) in h.heights_m.iter().enumerate() {
            for (j, z) in row.iter().enumerate() {
                vertices.push(Vector::new(h.origin_m[0] + i as f64 * h.cell_m, h.origin_m[1] + j as f64 * h.cell_m, h.origin_m[2] + z));
            }
        }
        let mut indices = Vec::with_capacity(2 * (n - 1) * (m - 1));
        for i in 0..n - 1 {
            for j in 0..m - 1 {
                let k = |a: usize, b: usize| (a * m + b) as u32;
                // Counter-clockwise seen from above, so the faces' normals point up.
                indices.push([k(i, j), k(i + 1, j), k(i + 1, j + 1)]);
                indices.push([k(i, j), k(i + 1, j + 1), k(i, j + 1)]);
            }
        }
        let shape = ColliderBuilder::trimesh(vertices, indices).map_err(|source| WorldBuildError::HeightField { index, source })?;
        out.push(world.colliders.insert(terrain(shape, h.friction)));
    }
    for (index, f) in course.rock_fields.iter().enumerate() {
        let rocks = f.rocks().map_err(|source| WorldBuildError::Rocks { index, source })?;
        for (k, rock) in rocks.iter().enumerate() {
            // The hull of the hull's vertices: the same polyhedron, as parry's own shape.
            let points: Vec<Vector> = rock.vertices_m.iter().map(vec3).collect();
            let shape = ColliderBuilder::convex_hull(&points).ok_or(WorldBuildError::RockCollider { field: index, rock: k })?;
            out.push(world.colliders.insert(terrain(shape, f.friction)));
        }
    }
    Ok(out)
}

/// A query filter that sees only the terrain.
pub fn terrain_only<'a>() -> QueryFilter<'a> {
    QueryFilter::default().groups(groups(Group::ALL, TERRAIN))
}

/// The terrain height under (x, y), cast from `from_z` down; `None` over the void.
pub fn terrain_height(world: &PhysicsWorld, x: f64, y: f64, from_z: f64) -> Option<f64> {
    let ray = Ray::new(Vector::new(x, y, from_z), Vector::new(0.0, 0.0, -1.0));
    world.cast_ray(&ray, 1.0e3, true, terrain_only()).map(|(_, t)| from_z - t)
}

/// The topmost terrain surface under (x, y): its height and its upward unit normal there, cast
/// from `from_z` down; `None` over the void.
pub fn terrain_surface(world: &PhysicsWorld, x: f64, y: f64, from_z: f64) -> Option<(f64, Vector)> {
    let ray = Ray::new(Vector::new(x, y, from_z), Vector::new(0.0, 0.0, -1.0));
    let query = world.query_pipeline_with_filter(terrain_only());
    query.cast_ray_and_get_normal(&ray, 1.0e3, true).map(|(_, hit)| (from_z - hit.time_of_impact, if hit.normal.z < 0.0 { -hit.normal } else { hit.normal }))
}

/// Applies torque `tau` about a revolute joint whose axis is `axis_child` in the child's frame:
/// `+tau axis` on the child and `-tau axis` on the parent (none for a fixed parent), which the
/// multibody projects onto exactly `tau` on the joint's coordinate and nothing else.
pub fn apply_joint_torque(bodies: &mut RigidBodySet, parent: Option<RigidBodyHandle>, child: RigidBodyHandle, axis_child: Vector, tau: f64) {
    let axis_world = bodies[child].position().rotation * axis_child;
    bodies[child].add_torque(axis_world * tau, true);
    if let Some(p) = parent {
        bodies[p].add_torque(-axis_world * tau, true);
    }
}

/// Adds a free dynamic box (an object, not terrain) at `pose` with half extents `half_m`,
/// mass `mass_kg` and friction `friction`. For tests and scenes.
pub fn add_free_box(world: &mut PhysicsWorld, pose: Pose, half_m: Vector, mass_kg: f64, friction: f64) -> RigidBodyHandle {
    let rb = world.bodies.insert(RigidBodyBuilder::dynamic().pose(pose).can_sleep(false));
    let c = ColliderBuilder::cuboid(half_m.x, half_m.y, half_m.z)
        .mass(mass_kg)
        .friction(friction)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .collision_groups(groups(OBJECT, Group::ALL));
    world.colliders.insert_with_parent(c, rb, &mut world.bodies);
    rb
}

/// Fraction of a body's largest principal moment added on every axis when some (not all) of
/// its moments are zero: far below anything measurable, enough for rapier to keep the others.
pub const SINGULAR_MOMENT_FLOOR: f64 = 1e-6;

/// Rapier's mass properties of a model body (the URDF links merged into it). Rapier keeps the
/// inverse principal moments and rebuilds the inertia by inverting their matrix, which gives
/// zero as soon as one moment is zero: a rod-like body would lose all its rotational inertia,
/// and its joint could be left with none. Such a body gets [`SINGULAR_MOMENT_FLOOR`] of its
/// largest moment added on every axis; a point mass (all moments zero) stays one, and a body
/// with a positive-definite inertia is handed over unchanged.
pub fn body_mass_properties(i: &Inertia) -> MassProperties {
    let r = &i.rotational_com;
    let mut inertia = Mat3::from_cols(Vector::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]), Vector::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]), Vector::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]));
    let moments = i.principal_moments();
    let tol = zero_tolerance(&moments);
    if moments[0] <= tol && moments[2] > tol {
        inertia += Mat3::IDENTITY * (SINGULAR_MOMENT_FLOOR * moments[2]);
    }
    MassProperties::with_inertia_matrix(vec3(&i.com), i.mass, inertia)
}

/// A rapier collider of `geometry` placed at `body_X_shape` on its body.
#[allow(non_snake_case)]
pub fn collider(geometry: &CollisionGeometry, body_X_shape: &Se3) -> ColliderBuilder {
    let pose = pose_of(body_X_shape);
    match *geometry {
        CollisionGeometry::Box { size_m: [x, y, z] } => ColliderBuilder::cuboid(x / 2.0, y / 2.0, z / 2.0).position(pose),
        CollisionGeometry::Sphere { radius_m } => ColliderBuilder::ball(radius_m).position(pose),
        CollisionGeometry::Capsule { radius_m, length_m } => ColliderBuilder::capsule_z(length_m / 2.0, radius_m).position(pose),
        // parry's cylinder runs along its y axis, the URDF's along z: turn y onto z.
        CollisionGeometry::Cylinder { radius_m, length_m } => {
            ColliderBuilder::cylinder(length_m / 2.0, radius_m).position(pose * Pose::from_rotation(Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2)))
        }
    }
}

/// Contact points at most this far apart are touches, m: rapier keeps resting contacts within
/// a fraction of a millimetre (0.08 mm under the standing robot, `physics` config).
pub const TOUCH_DISTANCE_M: f64 = 1e-3;

/// What a robot collider is, for contact reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// A shape of the body (the base): a box, or the robot's own shapes.
    Body,
    /// A thigh capsule, by foot index.
    Thigh(usize),
    /// A shin capsule, by foot index.
    Shin(usize),
    /// A foot sphere, by foot index.
    Foot(usize),
}

/// One actuated joint, in bus order.
#[derive(Clone, Debug)]
pub struct JointDof {
    /// Joint name.
    pub name: String,
    /// Model body the joint moves.
    pub body: usize,
    /// Index of the joint's coordinate in the multibody's generalised coordinates.
    pub dof: usize,
    /// Multibody link id of the child body.
    pub link: usize,
    /// Joint axis in the child body's frame (unit).
    pub axis_child: Vector,
    /// Position limits, rad (infinite for continuous joints).
    pub limits: [f64; 2],
}

/// The robot in the world.
#[derive(Clone, Debug)]
pub struct RobotPhysics {
    /// Rigid body of each model body.
    pub bodies: Vec<RigidBodyHandle>,
    /// Parent model body of each model body.
    pub parents: Vec<Option<usize>>,
    /// The multibody's root handle (for lookups).
    pub root_joint: MultibodyJointHandle,
    /// Actuated joints in bus order.
    pub joints: Vec<JointDof>,
    /// Foot frames: model body and placement in it, in config order (the quadrant order).
    pub feet: Vec<(usize, Se3)>,
    /// Robot colliders and what each is.
    pub parts: Vec<(ColliderHandle, Part)>,
    /// Total mass, kg.
    pub mass_kg: f64,
}

impl RobotPhysics {
    /// Builds the robot as a multibody with its base at `world_pose_base` and its joints at
    /// `q_rad` (bus order), at rest, with the colliders [`crate::robot_shapes`] chooses from
    /// the robot's description and `shapes`. Self-collision is off: robot colliders only meet
    /// terrain and objects.
    pub fn build(world: &mut PhysicsWorld, robot: &Robot, shapes: &ShapesConfig, world_pose_base: Pose, q_rad: &[f64]) -> Result<Self, WorldBuildError> {
        let model = &robot.model;
        check_sizes(robot)?;
        let q_body = joint_positions_by_body(robot, q_rad);
        let bodies = insert_bodies(world, robot, world_pose_base, &q_body);
        let root_joint = insert_joints(world, robot, &bodies)?;
        let joints = joint_dofs(world, robot, &bodies, root_joint);
        start_at(world, root_joint, &joints, q_rad);
        let (feet, parts) = insert_colliders(world, robot, shapes, &bodies)?;
        Ok(Self {
            bodies,
            parents: model.bodies.iter().map(|b| b.parent).collect(),
            root_joint,
            joints,
            feet,
            parts,
            mass_kg: model.total_mass(),
        })
    }

    /// The lowest point of any foot sphere, world z, m.
    pub fn lowest_foot_z(&self, world: &PhysicsWorld) -> f64 {
        self.parts
            .iter()
            .filter(|(_, p)| matches!(p, Part::Foot(_)))
            .filter_map(|(c, _)| world.colliders.get(*c))
            .map(|c| c.compute_aabb().mins.z)
            .fold(f64::INFINITY, f64::min)
    }

    /// The lowest point of any robot collider (body, thighs, shins, feet), world z, m.
    pub fn lowest_z(&self, world: &PhysicsWorld) -> f64 {
        self.parts.iter().filter_map(|(c, _)| world.colliders.get(*c)).map(|c| c.compute_aabb().mins.z).fold(f64::INFINITY, f64::min)
    }

    /// The multibody.
    pub fn multibody<'a>(&self, world: &'a PhysicsWorld) -> &'a Multibody {
        world.multibody_joints.get(self.root_joint).expect("robot multibody").0
    }

    /// The multibody, mutably.
    pub fn multibody_mut<'a>(&self, world: &'a mut PhysicsWorld) -> &'a mut Multibody {
        world.multibody_joints.get_mut(self.root_joint).expect("robot multibody").0
    }

    /// Joint positions and velocities, bus order.
    pub fn joint_state(&self, world: &PhysicsWorld, q: &mut [f64], qd: &mut [f64]) {
        let mb = self.multibody(world);
        let v = mb.generalized_velocity();
        for (i, j) in self.joints.iter().enumerate() {
            let link = mb.link(j.link).expect("link");
            q[i] = link.joint().coords()[3];
            qd[i] = v[j.dof];
        }
    }

    /// Applies joint torques `tau` (bus order) for the next step: clears the robot's external
    /// torques, then applies each joint's torque with [`apply_joint_torque`].
    pub fn apply_joint_torques(&self, world: &mut PhysicsWorld, tau: &[f64]) {
        for &h in &self.bodies {
            world.bodies[h].reset_torques(true);
        }
        for (j, &t) in self.joints.iter().zip(tau) {
            let parent = self.parents[j.body].map(|p| self.bodies[p]);
            apply_joint_torque(&mut world.bodies, parent, self.bodies[j.body], j.axis_child, t);
        }
    }

    /// World pose of model body `b`'s frame.
    pub fn body_pose(&self, world: &PhysicsWorld, b: usize) -> Pose {
        *world.bodies[self.bodies[b]].position()
    }

    /// World position of foot `k`'s frame (the sole).
    pub fn foot_position(&self, world: &PhysicsWorld, k: usize) -> Vector {
        let (b, x) = &self.feet[k];
        self.body_pose(world, *b) * vec3(&x.translation)
    }

    /// Contact force the terrain and objects exert on robot collider `c` over the last step,
    /// world frame, N: the normal and friction impulses the solver applied to it, divided by the
    /// step (so +z holds a foot up and friction opposes its slip).
    ///
    /// The solver pushes a pair's collider 1 along `-normal` (the manifold normal points from
    /// collider 1 to collider 2) and builds the friction basis on that direction: `impulse` is
    /// the size of the push on collider 1, and `tangent_impulse` its friction in the basis
    /// `t1 = (-normal).orthonormal_vector()`, `t2 = -normal x t1`, both summed over the step's
    /// substeps. Collider 2 gets the opposite of both. (This is rapier's per-point Coulomb
    /// friction, which it always uses for a multibody such as the robot.)
    pub fn contact_force(world: &PhysicsWorld, c: ColliderHandle) -> Vector {
        let dt = world.integration_parameters.dt;
        let mut total = Vector::ZERO;
        for pair in world.narrow_phase.contact_pairs_with(c) {
            let sign = if pair.collider1 == c { 1.0 } else { -1.0 };
            for m in pair.solver_manifolds() {
                let dir1 = -m.data.normal;
                let t1 = dir1.orthonormal_vector();
                let t2 = dir1.cross(t1);
                for p in &m.points {
                    let d = &p.data;
                    total += (dir1 * d.impulse + t1 * d.tangent_impulse.x + t2 * d.tangent_impulse.y) * sign;
                }
            }
        }
        total / dt
    }

    /// Deepest penetration of robot collider `c` into anything, m (zero when apart).
    pub fn penetration(world: &PhysicsWorld, c: ColliderHandle) -> f64 {
        let mut depth: f64 = 0.0;
        for pair in world.narrow_phase.contact_pairs_with(c) {
            if let Some((_, contact)) = pair.find_deepest_contact() {
                depth = depth.max(-contact.dist);
            }
        }
        depth
    }

    /// Whether robot collider `c` touches the terrain now: a contact point with the terrain
    /// at most [`TOUCH_DISTANCE_M`] apart. rapier's active contacts alone are not touches: they
    /// include speculative points out to its prediction distance (2 cm), so a shin passing 2 cm
    /// from a step's edge counted as touching it.
    pub fn touches_terrain(world: &PhysicsWorld, c: ColliderHandle) -> bool {
        Self::terrain_within(world, c, TOUCH_DISTANCE_M)
    }

    /// Whether robot collider `c` has an active contact point with the terrain at most
    /// `distance_m` apart (rapier keeps them out to its prediction distance).
    pub fn terrain_within(world: &PhysicsWorld, c: ColliderHandle, distance_m: f64) -> bool {
        world.narrow_phase.contact_pairs_with(c).any(|pair| {
            let other = if pair.collider1 == c { pair.collider2 } else { pair.collider1 };
            let terrain = world.colliders.get(other).is_some_and(|o| o.collision_groups().memberships.contains(TERRAIN));
            terrain && pair.has_any_active_contact() && pair.manifolds().iter().any(|m| m.points.iter().any(|p| p.dist <= distance_m))
        })
    }
}

/// Rejects a robot with more joints or feet than the samples carry.
fn check_sizes(robot: &Robot) -> Result<(), WorldBuildError> {
    let n = robot.config.bus_joint_order.len();
    if n > shared_types::MAX_JOINTS {
        return Err(WorldBuildError::TooMany { what: "joints", got: n, max: shared_types::MAX_JOINTS });
    }
    if robot.foot_frames.len() > shared_types::LEGS {
        return Err(WorldBuildError::TooMany { what: "feet", got: robot.foot_frames.len(), max: shared_types::LEGS });
    }
    Ok(())
}

/// Joint coordinates by model body, from the bus-order `q_rad` (0 where it is short).
fn joint_positions_by_body(robot: &Robot, q_rad: &[f64]) -> Vec<f64> {
    let model = &robot.model;
    let mut q_body = vec![0.0; model.bodies.len()];
    for (i, name) in robot.config.bus_joint_order.iter().enumerate() {
        if let Some(b) = model.body_of_joint(name) {
            q_body[b] = q_rad.get(i).copied().unwrap_or(0.0);
        }
    }
    q_body
}

/// Inserts one dynamic rigid body per model body, in model order, with its mass properties, at
/// its pose for the base at `world_pose_base` and the joints at `q_body`. Returns their handles.
fn insert_bodies(world: &mut PhysicsWorld, robot: &Robot, world_pose_base: Pose, q_body: &[f64]) -> Vec<RigidBodyHandle> {
    let model = &robot.model;
    let mut bodies = Vec::with_capacity(model.bodies.len());
    let mut world_poses: Vec<Pose> = Vec::with_capacity(model.bodies.len());
    for (b, body) in model.bodies.iter().enumerate() {
        let pose = match body.parent {
            None => world_pose_base,
            Some(p) => world_poses[p] * pose_of(&body.joint.placement(&body.parent_X_joint, body.placement_is_translation, q_body[b])),
        };
        world_poses.push(pose);
        let rb = RigidBodyBuilder::dynamic().pose(pose).additional_mass_properties(body_mass_properties(&body.inertia)).can_sleep(false);
        bodies.push(world.bodies.insert(rb));
    }
    bodies
}

/// Joins `bodies` into one multibody with a revolute joint per model joint, in model order.
/// Returns the first joint's handle, by which the multibody is looked up.
fn insert_joints(world: &mut PhysicsWorld, robot: &Robot, bodies: &[RigidBodyHandle]) -> Result<MultibodyJointHandle, WorldBuildError> {
    let model = &robot.model;
    let mut root_joint = None;
    for (b, body) in model.bodies.iter().enumerate().skip(1) {
        let Some(p) = body.parent else { continue };
        let axis = match body.joint {
            JointKind::Revolute { axis, .. } => vec3(&axis.into_inner()),
            other => return Err(WorldBuildError::UnsupportedJoint { joint: body.joint_name.clone(), kind: other.type_name() }),
        };
        // Rapier's revolute coordinate turns about the joint frame's x axis: align x with the
        // URDF axis on both sides, so the coordinate is the URDF joint angle itself.
        let align = Pose::from_rotation(Rotation::from_rotation_arc(Vector::X, axis));
        let mut joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(pose_of(&body.parent_X_joint) * align)
            .local_frame2(align)
            .contacts_enabled(false);
        if let Some(l) = body.limits {
            if l.lower.is_finite() && l.upper.is_finite() {
                joint = joint.limits(JointAxis::AngX, [l.lower, l.upper]);
            }
        }
        let h = world.multibody_joints.insert(bodies[p], bodies[b], joint.build(), true).ok_or(WorldBuildError::UnsupportedJoint { joint: body.joint_name.clone(), kind: "a loop" })?;
        root_joint.get_or_insert(h);
    }
    root_joint.ok_or(WorldBuildError::TooMany { what: "joints (none)", got: 0, max: 0 })
}

/// The actuated joints in bus order: body, multibody link and coordinate, axis, limits.
fn joint_dofs(world: &PhysicsWorld, robot: &Robot, bodies: &[RigidBodyHandle], root_joint: MultibodyJointHandle) -> Vec<JointDof> {
    let model = &robot.model;
    let mut joints = Vec::with_capacity(robot.config.bus_joint_order.len());
    for name in &robot.config.bus_joint_order {
        let b = model.body_of_joint(name).expect("config validated against the model");
        let link_id = world.multibody_joints.rigid_body_link(bodies[b]).expect("every joint body is a link").id;
        let axis = match model.bodies[b].joint {
            JointKind::Revolute { axis, .. } => vec3(&axis.into_inner()),
            _ => unreachable!("checked above"),
        };
        let limits = model.bodies[b].limits.map_or([f64::NEG_INFINITY, f64::INFINITY], |l| [l.lower, l.upper]);
        joints.push(JointDof { name: name.clone(), body: b, dof: 0, link: link_id, axis_child: axis, limits });
    }
    let (mb, _) = world.multibody_joints.get(root_joint).expect("just inserted");
    for j in &mut joints {
        j.dof = mb.link(j.link).expect("link exists").assembly_id();
    }
    joints
}

/// Puts the multibody at rest at `q_rad` (bus order) without joint damping. Its coordinates
/// begin at zero: displace them to q and rerun its forward kinematics so bodies and
/// coordinates agree.
fn start_at(world: &mut PhysicsWorld, root_joint: MultibodyJointHandle, joints: &[JointDof], q_rad: &[f64]) {
    let (mb, _) = world.multibody_joints.get_mut(root_joint).expect("just inserted");
    let mut disp = vec![0.0; mb.ndofs()];
    for (j, q) in joints.iter().zip(q_rad) {
        disp[j.dof] = *q;
    }
    mb.apply_displacements(&disp);
    // Rapier's joints damp at 0.1 N m s/rad by default; the actuator model owns all friction.
    mb.damping_mut().fill(0.0);
    mb.forward_kinematics(&world.bodies, true);
    mb.update_rigid_bodies(&mut world.bodies, true);
}

/// A foot: the model body it is on and its placement in that body.
type FootFrame = (usize, Se3);
/// A robot collider and what it is.
type PartCollider = (ColliderHandle, Part);

/// `c` as a robot collider: massless (the bodies carry the mass), with the robot's friction,
/// meeting only terrain and objects.
fn robot_collider(shapes: &ShapesConfig, c: ColliderBuilder) -> ColliderBuilder {
    c.density(0.0).friction(shapes.robot_friction).friction_combine_rule(CoefficientCombineRule::Min).collision_groups(groups(ROBOT, TERRAIN | OBJECT))
}

/// Inserts the robot's colliders: the body's shapes, then per foot its sphere, shin and thigh.
/// Returns the feet (model body, placement in it) and what each collider is.
fn insert_colliders(world: &mut PhysicsWorld, robot: &Robot, shapes: &ShapesConfig, bodies: &[RigidBodyHandle]) -> Result<(Vec<FootFrame>, Vec<PartCollider>), WorldBuildError> {
    let mut parts = Vec::new();
    for s in body_shapes(robot, shapes) {
        let c = world.colliders.insert_with_parent(robot_collider(shapes, collider(&s.geometry, &s.base_X_shape)), bodies[0], &mut world.bodies);
        parts.push((c, Part::Body));
    }
    let mut feet = Vec::new();
    for (k, &f) in robot.foot_frames.iter().enumerate() {
        let (foot, leg_parts) = insert_leg_colliders(world, robot, shapes, bodies, k, f)?;
        feet.push(foot);
        parts.extend(leg_parts);
    }
    Ok((feet, parts))
}

/// Inserts foot `k`'s sphere and shin capsule on the shin carrying model frame `frame_id`, and
/// a thigh capsule on its parent. Returns the foot (shin body, placement in it) and the three
/// colliders, foot first.
fn insert_leg_colliders(world: &mut PhysicsWorld, robot: &Robot, shapes: &ShapesConfig, bodies: &[RigidBodyHandle], k: usize, frame_id: usize) -> Result<(FootFrame, [PartCollider; 3]), WorldBuildError> {
    let model = &robot.model;
    let frame = &model.frames[frame_id];
    let shin = frame.body;
    let thigh = model.bodies[shin].parent.filter(|&t| t != 0).ok_or_else(|| WorldBuildError::FootNotOnLeg { foot: frame.name.clone() })?;
    let foot = vec3(&frame.body_X_frame.translation);
    let up = if foot.length() > 0.0 { -foot.normalize() } else { Vector::Z };
    let sphere = foot_sphere(robot, shapes, k);
    let (r, centre) = (sphere.radius_m, vec3(&sphere.centre_body_m));
    let foot_c = world.colliders.insert_with_parent(robot_collider(shapes, ColliderBuilder::ball(r)).translation(centre), bodies[shin], &mut world.bodies);
    // The shin capsule stops two foot radii above the sole, so only the foot touches
    // level ground.
    let shin_end = foot + up * (2.0 * r + shapes.shin_radius_m);
    let shin_c = world.colliders.insert_with_parent(robot_collider(shapes, ColliderBuilder::capsule_from_endpoints(Vector::ZERO, shin_end, shapes.shin_radius_m)), bodies[shin], &mut world.bodies);
    let knee = vec3(&model.bodies[shin].parent_X_joint.translation);
    let thigh_c = world.colliders.insert_with_parent(robot_collider(shapes, ColliderBuilder::capsule_from_endpoints(Vector::ZERO, knee, shapes.thigh_radius_m)), bodies[thigh], &mut world.bodies);
    Ok(((shin, frame.body_X_frame), [(foot_c, Part::Foot(k)), (shin_c, Part::Shin(k)), (thigh_c, Part::Thigh(k))]))
}
