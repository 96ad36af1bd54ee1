//! A rock's convex hull: parry3d's hull of its points, and its faces: the hull's triangles on
//! one plane merged into one convex polygon, its vertices counter-clockwise about its outward
//! normal. Two faces of a convex polyhedron never share a plane, so triangles are grouped by
//! plane alone.

use nalgebra::Vector3;
use parry3d_f64::math::Vector;
use parry3d_f64::transformation::try_convex_hull;

/// Largest difference of two triangles' unit normals, and of their planes' offsets (m), that
/// puts them on one face: coplanar points drawn on a plane are off it by rounding only
/// (1e-15); distinct random faces differ by far more.
const COPLANAR_TOLERANCE: f64 = 1e-9;

/// How far out of a face's plane a hull vertex may be (the hull's own check), m.
const INSIDE_TOLERANCE_M: f64 = 1e-9;

/// A planar face of a rock, world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RockFace {
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// The plane's offset: `normal . p = offset_m` on the face, m.
    pub offset_m: f64,
    /// The face's corners, counter-clockwise about `normal`, m.
    pub vertices_m: Vec<Vector3<f64>>,
    /// Its area, m^2.
    pub area_m2: f64,
}

/// Why a rock's points gave no hull.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HullError {
    /// parry refused the points.
    #[error("no convex hull: {0}")]
    Parry(String),
    /// The hull is flat or has fewer than four faces.
    #[error("the hull is degenerate (flat or under four faces)")]
    Degenerate,
    /// A hull vertex lies outside one of its faces (a numerical failure of the hull).
    #[error("the hull is not convex: a vertex lies {0:.3e} m outside a face")]
    NotConvex(f64),
}

/// A hull: vertices, triangles and faces.
pub(super) struct Hull {
    pub vertices_m: Vec<Vector3<f64>>,
    pub triangles: Vec<[u32; 3]>,
    pub faces: Vec<RockFace>,
}

/// The convex hull of `points` with its faces (module docs).
pub(super) fn hull(points: &[Vector3<f64>]) -> Result<Hull, HullError> {
    let input: Vec<Vector> = points.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
    let (vertices, triangles) = try_convex_hull(&input).map_err(|e| HullError::Parry(format!("{e:?}")))?;
    let vertices_m: Vec<Vector3<f64>> = vertices.iter().map(|v| Vector3::new(v.x, v.y, v.z)).collect();
    // Each face: its plane and the hull vertices on it.
    let mut planes: Vec<(Vector3<f64>, f64, Vec<u32>)> = Vec::new();
    for t in &triangles {
        let [a, b, c] = t.map(|i| vertices_m.get(i as usize).copied());
        let (Some(a), Some(b), Some(c)) = (a, b, c) else { return Err(HullError::Degenerate) };
        let Some(n) = (b - a).cross(&(c - a)).try_normalize(1e-12) else { continue };
        let d = n.dot(&a);
        let k = match planes.iter().position(|(m, e, _)| (m - n).norm() < COPLANAR_TOLERANCE && (e - d).abs() < COPLANAR_TOLERANCE) {
            Some(k) => k,
            None => {
                planes.push((n, d, Vec::new()));
                planes.len() - 1
            }
        };
        for i in *t {
            if !planes[k].2.contains(&i) {
                planes[k].2.push(i);
            }
        }
    }
    let faces: Vec<RockFace> = planes.into_iter().filter_map(|(n, d, ids)| face(n, d, ids.iter().map(|&i| vertices_m[i as usize]).collect())).collect();
    if faces.len() < 4 {
        return Err(HullError::Degenerate);
    }
    let worst = faces.iter().flat_map(|f| vertices_m.iter().map(move |p| f.normal.dot(p) - f.offset_m)).fold(f64::NEG_INFINITY, f64::max);
    if worst > INSIDE_TOLERANCE_M {
        return Err(HullError::NotConvex(worst));
    }
    Ok(Hull { vertices_m, triangles, faces })
}

/// The face on plane `normal . p = offset` through `corners` (the hull vertices on it, in no
/// order): the corners sorted by angle about their centroid, collinear ones dropped. None when
/// fewer than three remain.
fn face(normal: Vector3<f64>, offset_m: f64, corners: Vec<Vector3<f64>>) -> Option<RockFace> {
    let centre = corners.iter().sum::<Vector3<f64>>() / corners.len() as f64;
    let u = normal.cross(&if normal.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
    let v = normal.cross(&u);
    let in_plane = |p: &Vector3<f64>| ((p - centre).dot(&u), (p - centre).dot(&v));
    let mut sorted: Vec<(f64, Vector3<f64>)> = corners.iter().map(|p| (in_plane(p).1.atan2(in_plane(p).0), *p)).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut ring: Vec<Vector3<f64>> = sorted.into_iter().map(|(_, p)| p).collect();
    // Drop corners on the line through their neighbours (a point on a face's edge).
    let mut k = 0;
    while ring.len() >= 3 && k < ring.len() {
        let n = ring.len();
        let (prev, here, next) = (ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]);
        if (here - prev).cross(&(next - here)).dot(&normal).abs() < 1e-12 {
            ring.remove(k);
        } else {
            k += 1;
        }
    }
    if ring.len() < 3 {
        return None;
    }
    let area_m2 = 0.5 * (0..ring.len()).map(|i| ring[i].cross(&ring[(i + 1) % ring.len()]).dot(&normal)).sum::<f64>();
    (area_m2 > 0.0).then_some(RockFace { normal, offset_m, vertices_m: ring, area_m2 })
}
