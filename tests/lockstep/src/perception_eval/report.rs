//! The evaluation's report: rows per truth face and per perceived region, the acceptance
//! criteria, the failures against them and a table for people.

use std::fmt;

use serde::Deserialize;

/// The perceived region matched to a truth face.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceMatch {
    /// Index of the region in the perceived sample.
    pub index: usize,
    /// Its id.
    pub id: u32,
    /// Face area it lies on (within the match distance), m^2.
    pub overlap_m2: f64,
    /// Angle between the face's normal and the region's, deg.
    pub normal_error_deg: f64,
    /// |Height difference| of the planes at the face's centroid (vertical), m.
    pub height_error_m: f64,
    /// Largest |height difference| over the face's samples, m.
    pub height_error_max_m: f64,
}

/// One truth face.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceRow {
    /// Index of the face in the truth sample.
    pub index: usize,
    /// Its id.
    pub id: u32,
    /// True for the ground (`EvalConfig::ground_id`).
    pub ground: bool,
    /// The face's smaller side (its largest polygon's width), m.
    pub min_side_m: f64,
    /// Samples judged (inset, not under another face).
    pub samples: usize,
    /// Their area, m^2.
    pub area_m2: f64,
    /// Samples the caller's `observed` said were visible.
    pub observed_samples: usize,
    /// Their area, m^2.
    pub observed_area_m2: f64,
    /// The region on most of it, if any lies on it.
    pub matched: Option<FaceMatch>,
    /// Fraction of the samples on the matched region.
    pub coverage: f64,
    /// The same over the observed samples.
    pub coverage_observed: f64,
    /// Fraction of the samples on any region within `EvalConfig::any_region_distance_m`.
    pub coverage_any: f64,
    /// The same over the observed samples.
    pub coverage_any_observed: f64,
}

impl FaceRow {
    /// Fraction of the face observed.
    pub fn observed_fraction(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            self.observed_samples as f64 / self.samples as f64
        }
    }
}

/// One perceived region.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionRow {
    /// Index in the perceived sample.
    pub index: usize,
    /// Its id.
    pub id: u32,
    /// Its polygons' sampled area, m^2.
    pub area_m2: f64,
    /// Its normal's angle from vertical, deg.
    pub tilt_deg: f64,
    /// Ids of the truth faces it touches.
    pub touches: Vec<u32>,
    /// Fraction of its area on a truth face.
    pub on_face_fraction: f64,
    /// Its area over no truth face, m^2.
    pub gap_area_m2: f64,
    /// The part of that between two faces it touches, m^2.
    pub gap_between_area_m2: f64,
    /// The two faces (ids) with the most gap area between them.
    pub gap_between: Option<(u32, u32)>,
    /// `gap_between_area_m2` over `EvalConfig::max_gap_area_m2`.
    pub spans_gap: bool,
    /// More than `EvalConfig::spurious_fraction` of it on no face.
    pub spurious: bool,
}

/// The comparison of one perceived sample with the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalReport {
    /// Truth faces large enough to judge, in truth order.
    pub faces: Vec<FaceRow>,
    /// Perceived regions, in their order.
    pub regions: Vec<RegionRow>,
    /// Truth faces too small to judge.
    pub small_faces: usize,
}

/// The acceptance criteria (`[perception_eval.criteria]`); defaults are issue 15's.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Criteria {
    /// A matched region's normal error must be under this, deg. Default 2.
    pub max_normal_error_deg: f64,
    /// Its height error (at the face's centroid) must be under this, m. Default 0.01.
    pub max_height_error_m: f64,
    /// Coverage of the observed part of a face must reach this. Default 0.9.
    pub min_coverage: f64,
    /// Faces with less observed area than this are not judged, m^2. Default 0.01 (10 x 10 cm:
    /// what the scanner never saw, perception cannot find).
    pub min_observed_area_m2: f64,
    /// Judge the ground face's normal and height. Default true.
    pub judge_ground: bool,
    /// Judge the ground face's coverage too. Default false: perception keeps a map around the
    /// robot, the ground region spans the course and 3 m beyond.
    pub judge_ground_coverage: bool,
}

impl Default for Criteria {
    fn default() -> Self {
        Self { max_normal_error_deg: 2.0, max_height_error_m: 0.01, min_coverage: 0.9, min_observed_area_m2: 0.01, judge_ground: true, judge_ground_coverage: false }
    }
}

/// Why [`Criteria`] were refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CriteriaError {
    /// A bound that must be finite, zero or positive is not.
    #[error("perception_eval.criteria.{0} must be a finite number, zero or positive")]
    Negative(&'static str),
    /// `min_coverage` outside [0, 1].
    #[error("perception_eval.criteria.min_coverage must lie in [0, 1]")]
    Coverage,
}

impl Criteria {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), CriteriaError> {
        for (key, v) in [("max_normal_error_deg", self.max_normal_error_deg), ("max_height_error_m", self.max_height_error_m), ("min_observed_area_m2", self.min_observed_area_m2)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CriteriaError::Negative(key));
            }
        }
        if !(0.0..=1.0).contains(&self.min_coverage) {
            return Err(CriteriaError::Coverage);
        }
        Ok(())
    }
}

impl EvalReport {
    /// Every face and region that violates `criteria`, one line each (empty: accepted).
    pub fn failures(&self, criteria: &Criteria) -> Result<Vec<String>, CriteriaError> {
        criteria.validate()?;
        let mut out = Vec::new();
        for f in &self.faces {
            if (f.ground && !criteria.judge_ground) || f.observed_area_m2 < criteria.min_observed_area_m2 {
                continue;
            }
            let name = if f.ground { format!("ground face {}", f.id) } else { format!("face {}", f.id) };
            let Some(m) = &f.matched else {
                out.push(format!("{name}: not found ({:.3} m^2 observed, no region on it)", f.observed_area_m2));
                continue;
            };
            if not_below(m.normal_error_deg, criteria.max_normal_error_deg) {
                out.push(format!("{name}: region {} normal error {:.2} deg, limit {}", m.id, m.normal_error_deg, criteria.max_normal_error_deg));
            }
            if not_below(m.height_error_m, criteria.max_height_error_m) {
                out.push(format!("{name}: region {} height error {:.1} mm, limit {}", m.id, m.height_error_m * 1e3, criteria.max_height_error_m * 1e3));
            }
            if (!f.ground || criteria.judge_ground_coverage) && f.coverage_observed < criteria.min_coverage {
                out.push(format!("{name}: region {} covers {:.1} % of its observed area, limit {} %", m.id, f.coverage_observed * 100.0, criteria.min_coverage * 100.0));
            }
        }
        for r in &self.regions {
            if r.spans_gap {
                let (a, b) = r.gap_between.unwrap_or_default();
                out.push(format!("region {}: spans the gap between faces {a} and {b} ({:.4} m^2 over gaps between faces it touches)", r.id, r.gap_between_area_m2));
            }
            if r.spurious {
                out.push(format!("region {}: spurious, {:.0} % of its {:.3} m^2 on no truth face", r.id, (1.0 - r.on_face_fraction) * 100.0, r.area_m2));
            }
        }
        Ok(out)
    }
}

/// True unless `v < limit` (a NaN error fails).
fn not_below(v: f64, limit: f64) -> bool {
    v.partial_cmp(&limit) != Some(std::cmp::Ordering::Less)
}

impl fmt::Display for EvalReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "truth faces ({} too small to judge):", self.small_faces)?;
        writeln!(f, "{:>6} {:>8} {:>6} {:>6} {:>6} {:>8} {:>8} {:>8} {:>6} {:>6} {:>6} {:>6}", "face", "area_m2", "seen%", "region", "overlp", "nrm_deg", "h_mm", "hmax_mm", "cov%", "covO%", "any%", "anyO%")?;
        for r in &self.faces {
            let name = if r.ground { format!("g{}", r.id) } else { r.id.to_string() };
            let (region, overlap, normal, h, hmax) = match &r.matched {
                Some(m) => (m.id.to_string(), format!("{:.3}", m.overlap_m2), format!("{:.2}", m.normal_error_deg), format!("{:.1}", m.height_error_m * 1e3), format!("{:.1}", m.height_error_max_m * 1e3)),
                None => ("-".into(), "-".into(), "-".into(), "-".into(), "-".into()),
            };
            let pct = |v: f64| format!("{:.1}", v * 100.0);
            writeln!(f, "{name:>6} {:>8.3} {:>6} {region:>6} {overlap:>6} {normal:>8} {h:>8} {hmax:>8} {:>6} {:>6} {:>6} {:>6}", r.area_m2, pct(r.observed_fraction()), pct(r.coverage), pct(r.coverage_observed), pct(r.coverage_any), pct(r.coverage_any_observed))?;
        }
        writeln!(f, "perceived regions:")?;
        writeln!(f, "{:>6} {:>8} {:>6} {:>6} {:>8} {:>8} {:>6} {:>8}  touches", "region", "area_m2", "tilt", "onface", "gap_m2", "gapbtw", "spans", "spurious")?;
        for r in &self.regions {
            let touches: Vec<String> = r.touches.iter().map(u32::to_string).collect();
            writeln!(
                f,
                "{:>6} {:>8.3} {:>6.1} {:>6.1} {:>8.4} {:>8.4} {:>6} {:>8}  {}",
                r.id,
                r.area_m2,
                r.tilt_deg,
                r.on_face_fraction * 100.0,
                r.gap_area_m2,
                r.gap_between_area_m2,
                if r.spans_gap { "yes" } else { "no" },
                if r.spurious { "yes" } else { "no" },
                touches.join(",")
            )?;
        }
        Ok(())
    }
}
