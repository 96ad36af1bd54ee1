//! Courses: the terrain, friction, start and goal of a run, read from TOML, and the seeded
//! randomiser that makes a course's variants.
//!
//! Owns the course file format and its validation. It builds no physics (see
//! [`crate::world`]) and draws nothing (see [`crate::render`]).
//!
//! ## Format
//!
//! ```toml
//! name = "stepping-stones"
//! description = "what the paper ran here"
//! ground = { height_m = 0.0, friction = 0.8 }   # an unbounded floor; omit for none
//! start = { xy_m = [0.0, 0.0], yaw_rad = 0.0 }  # base above the terrain at the nominal height
//! goal = { xy_m = [3.0, 0.0], yaw_rad = 0.0 }
//! hints = { gait = "amble", speed_m_s = 0.125, swing_duration_s = 0.5, planner = "xgait", blind = false }
//! # hints.contact_friction = 0.55: the controller's friction on this ground (absent: its own)
//!
//! [[boxes]]        # a block, pallet, curb or tilted block; rpy tilts it about its centre
//! center_m = [1.0, 0.0, 0.1]
//! size_m = [0.4, 0.2, 0.2]
//! rpy_rad = [0.0, 0.0, 0.0]
//! friction = 0.8
//! randomized = true                # the randomiser may move it (default true)
//!
//! [[ramps]]        # a plane rising at `angle_deg` along its yaw from the bottom edge centre
//! bottom_center_m = [2.0, 0.0, 0.0]
//! length_m = 2.0
//! width_m = 2.0
//! angle_deg = 8.0
//!
//! [[height_fields]] # a grid of heights, rows along +x from `origin_m` (the first corner)
//! origin_m = [3.0, -1.0, 0.0]
//! cell_m = 0.1
//! heights_m = [[0.0, 0.1], [0.05, 0.0]]
//!
//! [[rock_fields]]  # irregular rocks (convex hulls of seeded points), one per cell (crate::rocks)
//! area_min_m = [0.7, -0.8]
//! area_max_m = [2.5, 0.8]
//! count = 11                       # rocks, placed at random without overlap
//! min_gap_m = 0.0                  # between two rocks' footprints
//! height_range_m = [0.13, 0.18]
//! footprint_range_m = [0.30, 0.45]
//! points = 16                      # points per rock
//! top_fraction = 0.85              # flat top against the footprint
//! top_tilt_max_deg = 5.0
//! seed = 1                         # the nominal layout; a variant draws a new one
//!
//! [random]         # ranges of the seeded variants (uniform, +- each value)
//! height_jitter_m = 0.01
//! position_jitter_m = 0.02
//! yaw_jitter_deg = 5.0
//! tilt_jitter_deg = 0.0
//! friction_range = [0.6, 0.9]
//! ```

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use crate::rocks::RockField;

/// Seeds a variant draws for a rock field before keeping the file's (module docs of
/// [`crate::rocks`]: a crowded field's layout can leave a rock no room).
pub const RESEED_TRIES: usize = 16;

/// A course file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Course {
    /// Course name (the file stem of the named courses).
    pub name: String,
    /// What the course is and which paper run it reproduces.
    #[serde(default)]
    pub description: String,
    /// The floor, unbounded; none for a course in the void (tests).
    #[serde(default)]
    pub ground: Option<Ground>,
    /// Where the robot starts.
    pub start: PlanarPose,
    /// Where the run's goal is.
    pub goal: PlanarPose,
    /// Gait and speed the paper used here.
    #[serde(default)]
    pub hints: Hints,
    /// Boxes: blocks, pallets, curbs, tilted blocks.
    #[serde(default)]
    pub boxes: Vec<BoxElement>,
    /// Inclined planes.
    #[serde(default)]
    pub ramps: Vec<Ramp>,
    /// Height grids (broken concrete, rocks).
    #[serde(default)]
    pub height_fields: Vec<HeightField>,
    /// Fields of irregular rocks.
    #[serde(default)]
    pub rock_fields: Vec<RockField>,
    /// Ranges of the randomised variants.
    #[serde(default)]
    pub random: Randomization,
}

/// The floor.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ground {
    /// Floor height, m. Default 0.
    #[serde(default)]
    pub height_m: f64,
    /// Friction coefficient. Default 0.8 (rubber on concrete).
    #[serde(default = "default_friction")]
    pub friction: f64,
}

fn default_friction() -> f64 {
    0.8
}

fn yes() -> bool {
    true
}

/// A position on the ground plane with a heading.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanarPose {
    /// x, y, m.
    pub xy_m: [f64; 2],
    /// Heading about z, rad. Default 0.
    #[serde(default)]
    pub yaw_rad: f64,
}

/// How the paper crossed the course.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Hints {
    /// `trot`, `amble` or `pace`.
    #[serde(default)]
    pub gait: String,
    /// Forward speed, m/s.
    #[serde(default)]
    pub speed_m_s: f64,
    /// Swing duration, s (0: the planner's default).
    #[serde(default)]
    pub swing_duration_s: f64,
    /// Double-support duration, s (0: the planner's default).
    #[serde(default)]
    pub double_support_s: f64,
    /// `xgait` (velocity streaming) or `astar` (goal planning).
    #[serde(default)]
    pub planner: String,
    /// True when the paper walked it without perception.
    #[serde(default)]
    pub blind: bool,
    /// Friction coefficient the controller's contact cones assume here (absent: the
    /// controller's own), as an operator sets it for the ground (sand, wet concrete): friction
    /// is not perceived. Below the ground's true friction, since a friction pyramid's edges
    /// reach it.
    #[serde(default)]
    pub contact_friction: Option<f64>,
}

/// A box.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxElement {
    /// Centre, m.
    pub center_m: [f64; 3],
    /// Full size along the box's own x, y, z, m.
    pub size_m: [f64; 3],
    /// Orientation, roll-pitch-yaw (fixed axes x, y, z), rad. Default level.
    #[serde(default)]
    pub rpy_rad: [f64; 3],
    /// Friction coefficient. Default 0.8.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Whether the randomiser may change it. Default true.
    #[serde(default = "yes")]
    pub randomized: bool,
}

/// An inclined plane (a thick slab whose top face rises at `angle_deg`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ramp {
    /// Centre of the bottom edge of the top face, m.
    pub bottom_center_m: [f64; 3],
    /// Length along the slope's direction (horizontal), m.
    pub length_m: f64,
    /// Width, m.
    pub width_m: f64,
    /// Rise angle, deg; negative descends.
    pub angle_deg: f64,
    /// Direction of the rise about z, rad. Default +x.
    #[serde(default)]
    pub yaw_rad: f64,
    /// Friction coefficient. Default 0.8.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Whether the randomiser may change it (angle by the tilt jitter). Default true.
    #[serde(default = "yes")]
    pub randomized: bool,
}

/// How far past a ramp's edge the randomiser looks for the box the ramp joins, m.
const JOIN_PROBE_M: f64 = 0.02;
/// How close that box's top must be to the edge's height to join it, m.
const JOIN_TOLERANCE_M: f64 = 0.01;

impl BoxElement {
    /// The height of this box's top at world (x, y) when the box is level (no roll or pitch)
    /// and (x, y) is over it.
    fn level_top_at(&self, x: f64, y: f64) -> Option<f64> {
        if self.rpy_rad[0] != 0.0 || self.rpy_rad[1] != 0.0 {
            return None;
        }
        let (s, c) = self.rpy_rad[2].sin_cos();
        let (dx, dy) = (x - self.center_m[0], y - self.center_m[1]);
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        (u.abs() <= self.size_m[0] / 2.0 && v.abs() <= self.size_m[1] / 2.0).then_some(self.center_m[2] + self.size_m[2] / 2.0)
    }
}

impl Ramp {
    /// Whether a level box of `boxes` continues the ramp's top face just past its far edge
    /// (`far`) or just before its start edge: the ramp leads onto (or off) that box.
    pub fn joins_a_box(&self, boxes: &[BoxElement], far: bool) -> bool {
        let (s, c) = self.yaw_rad.sin_cos();
        let [x0, y0, z0] = self.bottom_center_m;
        let (along, z) = if far { (self.length_m + JOIN_PROBE_M, z0 + self.length_m * self.angle_deg.to_radians().tan()) } else { (-JOIN_PROBE_M, z0) };
        boxes.iter().any(|b| b.level_top_at(x0 + along * c, y0 + along * s).is_some_and(|top| (top - z).abs() <= JOIN_TOLERANCE_M))
    }

    /// Tilts the ramp by `d_angle_deg` while its far edge stays where it is, at its height:
    /// the start edge moves along the ramp's direction and the length changes so the rise is
    /// kept. A level ramp, or a tilt that would flip the slope's sign, has no rise to keep: it
    /// turns about its start edge instead.
    pub fn tilt_keeping_far_edge(&mut self, d_angle_deg: f64) {
        let new_deg = self.angle_deg + d_angle_deg;
        if self.angle_deg == 0.0 || new_deg == 0.0 || new_deg.signum() != self.angle_deg.signum() {
            self.angle_deg = new_deg;
            return;
        }
        let rise = self.length_m * self.angle_deg.to_radians().tan();
        let new_length = rise / new_deg.to_radians().tan();
        let shift = self.length_m - new_length;
        let (s, c) = self.yaw_rad.sin_cos();
        self.bottom_center_m[0] += shift * c;
        self.bottom_center_m[1] += shift * s;
        self.length_m = new_length;
        self.angle_deg = new_deg;
    }
}

/// A height grid: `heights_m[i][j]` is the height at `origin + (i cell, j cell)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HeightField {
    /// Corner of the grid (i = 0, j = 0); its z is added to every height, m.
    pub origin_m: [f64; 3],
    /// Grid spacing, m.
    pub cell_m: f64,
    /// Rows along +x, columns along +y, m; at least 2 x 2, all rows equally long.
    pub heights_m: Vec<Vec<f64>>,
    /// Friction coefficient. Default 0.8.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Whether the randomiser may change it (every height by the height jitter). Default true.
    #[serde(default = "yes")]
    pub randomized: bool,
}

/// Ranges of the randomised variants: each randomised element gets an independent uniform draw
/// within +- each value (friction within `friction_range`). All zero: variants equal the course.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Randomization {
    /// Block height change, m (the block's bottom stays put); height-field heights too.
    #[serde(default)]
    pub height_jitter_m: f64,
    /// Horizontal displacement of each block, m (changes the gaps between them).
    #[serde(default)]
    pub position_jitter_m: f64,
    /// Heading change of each block, deg.
    #[serde(default)]
    pub yaw_jitter_deg: f64,
    /// Roll and pitch change of each block and the angle of each ramp, deg. A ramp whose far
    /// edge meets a box and whose start does not keeps meeting it
    /// ([`Ramp::tilt_keeping_far_edge`]); any other turns about its start edge.
    #[serde(default)]
    pub tilt_jitter_deg: f64,
    /// Friction drawn in this range for every randomised element and the floor; none keeps
    /// each element's.
    #[serde(default)]
    pub friction_range: Option<[f64; 2]>,
}

/// Why a course could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum CourseLoadError {
    /// The file could not be read.
    #[error("cannot read course {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not TOML of this format (unknown keys are refused here).
    #[error("course {path}: {}{}", source.message(), if line.is_empty() { String::new() } else { format!(" (at `{line}`)") })]
    Parse {
        /// The file.
        path: String,
        /// The line the parser stopped on, trimmed (empty when it names none): a value of the
        /// wrong type is told by its key there.
        line: String,
        /// The parser's error; its message names an unknown key (boxed: the error stays small).
        source: Box<toml::de::Error>,
    },
    /// A value does not make a course.
    #[error("course {path}: `{key}`: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// The key, with the element's index.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A course name that is not one of the six and not a file.
    #[error("`{name}` is neither a course file nor one of the named courses ({known})")]
    Unknown {
        /// What was asked for.
        name: String,
        /// The named courses.
        known: String,
    },
}

/// The line of `text` holding byte `span.start`, trimmed; empty without a span.
fn line_at(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(before) = span.and_then(|r| text.get(..r.start)) else { return String::new() };
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    text[start..].lines().next().unwrap_or("").trim().to_string()
}

/// The six courses of DESIGN.md section 4, by file stem under `services/sim/courses/`.
pub const NAMED_COURSES: [&str; 6] = ["stepping-stones", "slope-trot", "gym-platform", "rock-field", "blind-rocks", "flat-trot"];

impl Course {
    /// Parses a course from TOML text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, CourseLoadError> {
        let c: Course = toml::from_str(text).map_err(|e| CourseLoadError::Parse { path: source.to_string(), line: line_at(text, e.span()), source: Box::new(e) })?;
        c.validate().map_err(|(key, message)| CourseLoadError::Invalid { path: source.to_string(), key, message })?;
        Ok(c)
    }

    /// Reads a course file.
    pub fn from_file(path: &Path) -> Result<Self, CourseLoadError> {
        let text = std::fs::read_to_string(path).map_err(|source| CourseLoadError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// A named course (`stepping-stones`, ...) or a course file path.
    pub fn find(name_or_path: &str) -> Result<Self, CourseLoadError> {
        if NAMED_COURSES.contains(&name_or_path) {
            return Self::from_file(&crate::config::courses_dir().join(format!("{name_or_path}.toml")));
        }
        let p = Path::new(name_or_path);
        if p.is_file() {
            return Self::from_file(p);
        }
        Err(CourseLoadError::Unknown { name: name_or_path.to_string(), known: NAMED_COURSES.join(", ") })
    }

    /// An empty floor at height zero, friction `friction`: the default course.
    pub fn flat(friction: f64) -> Self {
        Course {
            name: "flat".into(),
            description: "an unbounded flat floor".into(),
            ground: Some(Ground { height_m: 0.0, friction }),
            start: PlanarPose { xy_m: [0.0, 0.0], yaw_rad: 0.0 },
            goal: PlanarPose { xy_m: [5.0, 0.0], yaw_rad: 0.0 },
            hints: Hints::default(),
            boxes: Vec::new(),
            ramps: Vec::new(),
            height_fields: Vec::new(),
            rock_fields: Vec::new(),
            random: Randomization::default(),
        }
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: String, m: &str| Err((k, m.to_string()));
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        // False for NaN too.
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let friction_ok = |f: f64| f.is_finite() && f >= 0.0;
        if let Some(g) = &self.ground {
            if !g.height_m.is_finite() || !friction_ok(g.friction) {
                return bad("ground".into(), "height must be finite and friction zero or positive");
            }
        }
        if self.hints.contact_friction.is_some_and(|f| !(0.1..=2.0).contains(&f)) {
            return bad("hints.contact_friction".into(), "must be 0.1-2 (omit it for the controller's own)");
        }
        if !finite(&self.start.xy_m) || !finite(&self.goal.xy_m) || !self.start.yaw_rad.is_finite() || !self.goal.yaw_rad.is_finite() {
            return bad("start".into(), "start and goal must be finite");
        }
        for (i, b) in self.boxes.iter().enumerate() {
            if !finite(&b.center_m) || !finite(&b.rpy_rad) || !b.size_m.iter().all(|s| s.is_finite() && *s > 0.0) {
                return bad(format!("boxes[{i}]"), "needs a finite centre and orientation and a positive size");
            }
            if !friction_ok(b.friction) {
                return bad(format!("boxes[{i}].friction"), "must be zero or positive");
            }
        }
        for (i, r) in self.ramps.iter().enumerate() {
            let ok = finite(&r.bottom_center_m) && positive(r.length_m) && positive(r.width_m) && r.angle_deg.is_finite() && r.angle_deg.abs() < 80.0 && r.yaw_rad.is_finite();
            if !ok {
                return bad(format!("ramps[{i}]"), "needs a finite edge, positive length and width, and |angle| < 80 deg");
            }
            if !friction_ok(r.friction) {
                return bad(format!("ramps[{i}].friction"), "must be zero or positive");
            }
        }
        for (i, h) in self.height_fields.iter().enumerate() {
            let cols = h.heights_m.first().map_or(0, Vec::len);
            if h.heights_m.len() < 2 || cols < 2 || h.heights_m.iter().any(|r| r.len() != cols) {
                return bad(format!("height_fields[{i}].heights_m"), "needs at least 2 x 2 heights in equal rows");
            }
            if !positive(h.cell_m) || !finite(&h.origin_m) || !h.heights_m.iter().all(|r| finite(r)) {
                return bad(format!("height_fields[{i}]"), "needs a positive cell and finite heights");
            }
            if !friction_ok(h.friction) {
                return bad(format!("height_fields[{i}].friction"), "must be zero or positive");
            }
        }
        for (i, f) in self.rock_fields.iter().enumerate() {
            // Generating the rocks checks the values and that every rock has a hull.
            if let Err(e) = f.rocks() {
                return match e {
                    crate::rocks::RockFieldError::Invalid { key, message } => Err((format!("rock_fields[{i}].{key}"), message)),
                    hull => Err((format!("rock_fields[{i}]"), hull.to_string())),
                };
            }
        }
        let r = &self.random;
        if ![r.height_jitter_m, r.position_jitter_m, r.yaw_jitter_deg, r.tilt_jitter_deg].iter().all(|v| v.is_finite() && *v >= 0.0) {
            return bad("random".into(), "jitters must be zero or positive");
        }
        if let Some([lo, hi]) = r.friction_range {
            if !(friction_ok(lo) && hi >= lo && hi.is_finite()) {
                return bad("random.friction_range".into(), "needs 0 <= min <= max");
            }
        }
        Ok(())
    }

    /// The variant of this course for `seed`: every randomised element redrawn within the
    /// ranges of `[random]`. The same seed gives the same variant; elements are drawn in file
    /// order (boxes, ramps, height fields, rock fields), each with its own fixed number of
    /// draws but the rock fields. A rock field gets a new seed (a new layout and new rocks
    /// within its own ranges): the first of [`RESEED_TRIES`] draws whose rocks all fit.
    pub fn randomized(&self, seed: u64) -> Course {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let r = self.random.clone();
        let mut u = |half: f64| if half > 0.0 { rng.random_range(-half..=half) } else { 0.0 };
        let mut out = self.clone();
        out.name = format!("{}@{seed}", self.name);
        let mut frictions = Vec::new();
        for b in out.boxes.iter_mut().filter(|b| b.randomized) {
            let dh = u(r.height_jitter_m).max(0.01 - b.size_m[2]);
            b.size_m[2] += dh;
            b.center_m[2] += dh / 2.0;
            b.center_m[0] += u(r.position_jitter_m);
            b.center_m[1] += u(r.position_jitter_m);
            b.rpy_rad[0] += u(r.tilt_jitter_deg).to_radians();
            b.rpy_rad[1] += u(r.tilt_jitter_deg).to_radians();
            b.rpy_rad[2] += u(r.yaw_jitter_deg).to_radians();
            frictions.push(u(0.5) + 0.5);
        }
        for (ramp, nominal) in out.ramps.iter_mut().zip(&self.ramps).filter(|(x, _)| x.randomized) {
            // A ramp onto a box (the slope course's plateau) keeps meeting it; one that starts
            // from a box (the rock field's curb), or joins nothing, turns about its start edge.
            let d = u(r.tilt_jitter_deg);
            if nominal.joins_a_box(&self.boxes, true) && !nominal.joins_a_box(&self.boxes, false) {
                ramp.tilt_keeping_far_edge(d);
            } else {
                ramp.angle_deg += d;
            }
            frictions.push(u(0.5) + 0.5);
        }
        for h in out.height_fields.iter_mut().filter(|x| x.randomized) {
            for v in h.heights_m.iter_mut().flatten() {
                *v += u(r.height_jitter_m);
            }
            frictions.push(u(0.5) + 0.5);
        }
        for f in out.rock_fields.iter_mut().filter(|x| x.randomized) {
            // The first of a few seeds whose rocks all find room (a crowded field refuses some
            // layouts), else the file's. Two uniform draws make one 64-bit seed.
            let nominal = f.seed;
            let found = (0..RESEED_TRIES).any(|_| {
                let (hi, lo) = (u(0.5) + 0.5, u(0.5) + 0.5);
                f.seed = (((hi * f64::from(u32::MAX)) as u64) << 32) | (lo * f64::from(u32::MAX)) as u64;
                f.rocks().is_ok()
            });
            if !found {
                f.seed = nominal;
            }
            frictions.push(u(0.5) + 0.5);
        }
        let ground_draw = u(0.5) + 0.5;
        if let Some([lo, hi]) = r.friction_range {
            if let Some(g) = &mut out.ground {
                g.friction = lo + ground_draw * (hi - lo);
            }
            let mut f = frictions.into_iter().map(|t| lo + t * (hi - lo));
            let targets = out
                .boxes
                .iter_mut()
                .filter(|b| b.randomized)
                .map(|b| &mut b.friction)
                .chain(out.ramps.iter_mut().filter(|x| x.randomized).map(|x| &mut x.friction))
                .chain(out.height_fields.iter_mut().filter(|x| x.randomized).map(|x| &mut x.friction))
                .chain(out.rock_fields.iter_mut().filter(|x| x.randomized).map(|x| &mut x.friction));
            for (slot, v) in targets.zip(&mut f) {
                *slot = v;
            }
        }
        out
    }

    /// The axis-aligned extent of the terrain elements in x and y, `[min_x, min_y, max_x,
    /// max_y]`, including start and goal; the floor is unbounded and not counted.
    pub fn extent_xy(&self) -> [f64; 4] {
        let mut e = [self.start.xy_m[0], self.start.xy_m[1], self.start.xy_m[0], self.start.xy_m[1]];
        let mut add = |x: f64, y: f64| {
            e[0] = e[0].min(x);
            e[1] = e[1].min(y);
            e[2] = e[2].max(x);
            e[3] = e[3].max(y);
        };
        add(self.goal.xy_m[0], self.goal.xy_m[1]);
        for b in &self.boxes {
            let r = 0.5 * (b.size_m[0].hypot(b.size_m[1]));
            add(b.center_m[0] - r, b.center_m[1] - r);
            add(b.center_m[0] + r, b.center_m[1] + r);
        }
        for ramp in &self.ramps {
            let (s, c) = ramp.yaw_rad.sin_cos();
            let [x, y, _] = ramp.bottom_center_m;
            for (a, w) in [(0.0, -0.5), (0.0, 0.5), (1.0, -0.5), (1.0, 0.5)] {
                let (dx, dy) = (a * ramp.length_m, w * ramp.width_m);
                add(x + c * dx - s * dy, y + s * dx + c * dy);
            }
        }
        for h in &self.height_fields {
            add(h.origin_m[0], h.origin_m[1]);
            add(h.origin_m[0] + (h.heights_m.len() - 1) as f64 * h.cell_m, h.origin_m[1] + (h.heights_m[0].len() - 1) as f64 * h.cell_m);
        }
        for f in &self.rock_fields {
            let [x0, y0, x1, y1] = f.extent_xy();
            add(x0, y0);
            add(x1, y1);
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_are_refused_with_their_name() {
        let text = "name = 'x'\nstart = { xy_m = [0.0, 0.0] }\ngoal = { xy_m = [1.0, 0.0] }\n[[boxes]]\ncenter_m = [0.0, 0.0, 0.1]\nsize_m = [1.0, 1.0, 0.2]\nheight = 3\n";
        let e = Course::from_toml_str(text, "t.toml").unwrap_err().to_string();
        assert!(e.contains("height"), "{e}");
    }

    #[test]
    fn a_ragged_height_field_is_refused() {
        let text = "name = 'x'\nstart = { xy_m = [0.0, 0.0] }\ngoal = { xy_m = [1.0, 0.0] }\n[[height_fields]]\norigin_m = [0.0, 0.0, 0.0]\ncell_m = 0.1\nheights_m = [[0.0, 0.1], [0.0]]\n";
        let e = Course::from_toml_str(text, "t.toml").unwrap_err().to_string();
        assert!(e.contains("height_fields[0].heights_m"), "{e}");
    }

    #[test]
    fn the_contact_friction_hint_is_absent_unless_set_and_refused_out_of_range() {
        let base = "name = 'x'\nstart = { xy_m = [0.0, 0.0] }\ngoal = { xy_m = [1.0, 0.0] }\n";
        assert_eq!(Course::from_toml_str(base, "t.toml").unwrap().hints.contact_friction, None);
        let set = Course::from_toml_str(&format!("{base}hints = {{ contact_friction = 0.55 }}\n"), "t.toml").unwrap();
        assert_eq!(set.hints.contact_friction, Some(0.55));
        for bad in ["-0.5", "nan", "0.0", "0.05", "3.0", "inf"] {
            let e = Course::from_toml_str(&format!("{base}hints = {{ contact_friction = {bad} }}\n"), "t.toml").unwrap_err().to_string();
            assert!(e.contains("hints.contact_friction"), "{bad}: {e}");
        }
    }

    const ROCKS: &str = "name = 'x'\nstart = { xy_m = [0.0, 0.0] }\ngoal = { xy_m = [3.0, 0.0] }\n[[rock_fields]]\narea_min_m = [0.7, -0.8]\narea_max_m = [2.5, 0.8]\n";

    #[test]
    fn bad_rock_field_values_are_refused_with_their_key() {
        assert_eq!(Course::from_toml_str(&format!("{ROCKS}count = 9\n"), "t.toml").unwrap().rock_fields[0].rocks().unwrap().len(), 9);
        assert!(Course::from_toml_str(ROCKS, "t.toml").unwrap_err().to_string().contains("count"), "count is required");
        for (line, key) in [
            ("height_range_m = [0.18, 0.13]", "rock_fields[0].height_range_m"),
            ("points = 3", "rock_fields[0].points"),
            ("count = 60", "rock_fields[0].count"),
            ("count = 200", "rock_fields[0].count"),
            ("min_gap_m = -0.1", "rock_fields[0].min_gap_m"),
            ("top_tilt_max_deg = nan", "rock_fields[0].top_tilt_max_deg"),
            ("footprint_range_m = [0.3, -0.4]", "rock_fields[0].footprint_range_m"),
            ("pointz = 16", "pointz"),
            ("points = -1", "points"),
        ] {
            let count = if line.starts_with("count") { "" } else { "count = 9\n" };
            let e = Course::from_toml_str(&format!("{ROCKS}{count}{line}\n"), "t.toml").unwrap_err().to_string();
            assert!(e.contains(key), "{line}: {e}");
        }
    }

    #[test]
    fn a_variant_redraws_the_rocks_within_the_files_ranges() {
        let c = Course::from_toml_str(&format!("{ROCKS}count = 9\nseed = 4\n[random]\nfriction_range = [0.6, 0.9]\n"), "t.toml").unwrap();
        let nominal = c.rock_fields[0].rocks().unwrap();
        assert_eq!(nominal, c.rock_fields[0].rocks().unwrap(), "the file's seed is the nominal layout");
        for seed in 1..=5 {
            let v = c.randomized(seed);
            assert_eq!(v, c.randomized(seed), "a variant is a function of its seed");
            let f = &v.rock_fields[0];
            assert_ne!(f.seed, c.rock_fields[0].seed, "@{seed}: a new layout seed");
            assert!((0.6..=0.9).contains(&f.friction), "@{seed}: friction {}", f.friction);
            let rocks = f.rocks().unwrap();
            assert_eq!(rocks.len(), nominal.len(), "@{seed}: as many rocks");
            assert_ne!(rocks, nominal, "@{seed}: other rocks");
            for r in &rocks {
                assert!((0.13..=0.18).contains(&r.height_m) && r.footprint_m[0] <= 0.45 && r.footprint_m[1] >= 0.30, "@{seed}: {} m high, {:?}", r.height_m, r.footprint_m);
                let [x0, y0, x1, y1] = f.extent_xy();
                assert!(r.vertices_m.iter().all(|p| p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1), "@{seed}: within the area");
            }
        }
        let mut fixed = c.clone();
        fixed.rock_fields[0].randomized = false;
        assert_eq!(fixed.randomized(2).rock_fields, fixed.rock_fields, "randomized = false keeps the field");
    }
}
