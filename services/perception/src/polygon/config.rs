//! The polygonisation settings (`[polygon]`) and their check.

use serde::Deserialize;
use shared_types::types::perception::{MAX_CONVEX_POLYGONS, MAX_HULL_VERTICES, MAX_POLYGON_VERTICES};

/// How one planar region's points become a concave hull and convex polygons (`[polygon]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolygonConfig {
    /// Longest Delaunay edge kept in the alpha complex, m. Default 0.10: IHMC REA's concave hull
    /// edge length threshold for LIDAR regions (about five times the 2 cm point spacing, so
    /// uneven density does not open false holes; gaps wider than a foot do).
    pub edge_length_m: f64,
    /// Deepest pocket or hole a convex polygon may cover, m. Default 0.10: REA's concavity depth
    /// for Lien and Amato's approximate convex decomposition (a pocket shallower than a foot
    /// costs the planner nothing; a deeper one becomes a cut).
    pub concavity_depth_m: f64,
    /// Most vertices of the simplified concave hull. Default 128: `MAX_HULL_VERTICES` of the
    /// `PlanarRegion` sample.
    pub max_hull_vertices: usize,
    /// Most convex polygons kept per region (the largest). Default 16: `MAX_CONVEX_POLYGONS`.
    pub max_polygons: usize,
    /// Most vertices per convex polygon. Default 16: `MAX_POLYGON_VERTICES`.
    pub max_polygon_vertices: usize,
    /// Smallest convex polygon kept, m^2. Default 0.0025: a 5 x 5 cm piece holds no foot
    /// (LLAMA's feet are about 5 cm across, and a foothold needs margin around them).
    pub min_polygon_area_m2: f64,
    /// Douglas-Peucker tolerance of the hull and hole simplification, m. Default 0.01: half the
    /// LIDAR point spacing, below the sensor's range noise, so simplification removes noise
    /// steps and keeps shape; a hull that would keep more than `max_hull_vertices` keeps the
    /// vertices that deviate most.
    pub simplify_tolerance_m: f64,
}

impl Default for PolygonConfig {
    fn default() -> Self {
        Self {
            edge_length_m: 0.10,
            concavity_depth_m: 0.10,
            max_hull_vertices: MAX_HULL_VERTICES,
            max_polygons: MAX_CONVEX_POLYGONS,
            max_polygon_vertices: MAX_POLYGON_VERTICES,
            min_polygon_area_m2: 0.0025,
            simplify_tolerance_m: 0.01,
        }
    }
}

/// Why a [`PolygonConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PolygonConfigError {
    /// A length or area is not a positive finite number (`min_polygon_area_m2`: not zero or
    /// positive).
    #[error("polygon.{0} must be a positive finite number")]
    NotPositive(&'static str),
    /// A count lies outside what the `PlanarRegion` sample holds (or a polygon needs).
    #[error("polygon.{key} must lie in [{min}, {max}]")]
    CountOutOfRange {
        /// The key.
        key: &'static str,
        /// Smallest allowed.
        min: usize,
        /// Largest allowed (the sample's capacity).
        max: usize,
    },
}

impl PolygonConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PolygonConfigError> {
        for (key, v) in [
            ("edge_length_m", self.edge_length_m),
            ("concavity_depth_m", self.concavity_depth_m),
            ("simplify_tolerance_m", self.simplify_tolerance_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PolygonConfigError::NotPositive(key));
            }
        }
        if !(self.min_polygon_area_m2.is_finite() && self.min_polygon_area_m2 >= 0.0) {
            return Err(PolygonConfigError::NotPositive("min_polygon_area_m2"));
        }
        for (key, v, min, max) in [
            ("max_hull_vertices", self.max_hull_vertices, 3, MAX_HULL_VERTICES),
            ("max_polygons", self.max_polygons, 1, MAX_CONVEX_POLYGONS),
            ("max_polygon_vertices", self.max_polygon_vertices, 3, MAX_POLYGON_VERTICES),
        ] {
            if !(min..=max).contains(&v) {
                return Err(PolygonConfigError::CountOutOfRange { key, min, max });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_matches_the_sample() {
        let c = PolygonConfig::default();
        assert_eq!(c.validate(), Ok(()));
        assert_eq!(c.max_hull_vertices, 128);
        assert_eq!(c.max_polygons, 16);
        assert_eq!(c.max_polygon_vertices, 16);
    }

    #[test]
    fn toml_keys_are_checked() {
        let c: PolygonConfig = toml::from_str("edge_length_m = 0.2").unwrap();
        assert_eq!(c.edge_length_m, 0.2);
        assert_eq!(c.concavity_depth_m, 0.10);
        assert!(toml::from_str::<PolygonConfig>("edge_length = 0.2").is_err());
    }

    #[test]
    fn validate_names_the_key() {
        let bad = PolygonConfig { concavity_depth_m: f64::NAN, ..PolygonConfig::default() };
        assert_eq!(bad.validate(), Err(PolygonConfigError::NotPositive("concavity_depth_m")));
        let bad = PolygonConfig { min_polygon_area_m2: -1.0, ..PolygonConfig::default() };
        assert_eq!(bad.validate(), Err(PolygonConfigError::NotPositive("min_polygon_area_m2")));
        let bad = PolygonConfig { max_polygon_vertices: 17, ..PolygonConfig::default() };
        assert_eq!(bad.validate(), Err(PolygonConfigError::CountOutOfRange { key: "max_polygon_vertices", min: 3, max: 16 }));
        let bad = PolygonConfig { max_hull_vertices: 2, ..PolygonConfig::default() };
        assert!(matches!(bad.validate(), Err(PolygonConfigError::CountOutOfRange { key: "max_hull_vertices", .. })));
    }
}
