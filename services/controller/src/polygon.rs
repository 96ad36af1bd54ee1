//! Support polygons in the ground plane: the convex hull of the feet in contact, shrunk by a
//! margin, and the projection of a point into it. Used to keep the reference CoP inside the
//! support and to keep adjusted steps on their planar region.

use nalgebra::Vector2;

/// Most vertices handled (four feet, or a region's convex polygon).
pub const MAX_VERTICES: usize = 16;

/// A convex polygon, counter-clockwise, of at most [`MAX_VERTICES`] vertices, held inline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvexPolygon {
    vertices: [Vector2<f64>; MAX_VERTICES],
    len: usize,
}

fn cross(o: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

impl ConvexPolygon {
    /// The convex hull of `points` (Andrew's monotone chain); at most [`MAX_VERTICES`] points are used.
    pub fn hull(points: &[Vector2<f64>]) -> Self {
        let mut pts = [Vector2::zeros(); MAX_VERTICES];
        let n = points.len().min(MAX_VERTICES);
        pts[..n].copy_from_slice(&points[..n]);
        let pts = &mut pts[..n];
        pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        let mut hull = [Vector2::zeros(); MAX_VERTICES * 2];
        let mut k = 0;
        for &p in pts.iter() {
            while k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0.0 {
                k -= 1;
            }
            hull[k] = p;
            k += 1;
        }
        let lower = k + 1;
        for &p in pts.iter().rev().skip(1) {
            while k >= lower && cross(hull[k - 2], hull[k - 1], p) <= 0.0 {
                k -= 1;
            }
            hull[k] = p;
            k += 1;
        }
        let len = if n <= 1 { n } else { (k - 1).min(MAX_VERTICES) };
        let mut vertices = [Vector2::zeros(); MAX_VERTICES];
        if n == 1 {
            vertices[0] = pts[0];
        } else {
            vertices[..len].copy_from_slice(&hull[..len]);
        }
        Self { vertices, len }
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vector2<f64>] {
        &self.vertices[..self.len]
    }

    /// Area, m^2 (0 for fewer than three vertices).
    pub fn area(&self) -> f64 {
        let v = self.vertices();
        if v.len() < 3 {
            return 0.0;
        }
        (0..v.len()).map(|i| v[i].perp(&v[(i + 1) % v.len()])).sum::<f64>() * 0.5
    }

    /// Smallest distance from `p` to the inside of each edge (positive inside); meaningful for
    /// three or more vertices.
    pub fn inner_distance(&self, p: Vector2<f64>) -> f64 {
        let v = self.vertices();
        (0..v.len())
            .map(|i| {
                let a = v[i];
                let b = v[(i + 1) % v.len()];
                let e = b - a;
                e.perp(&(p - a)) / e.norm().max(1e-12)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The point nearest `p` that lies at least `margin` inside the polygon. A polygon without
    /// area (two feet: a segment; one foot: a point) is handled as the segment or point itself,
    /// with the margin kept from the segment's ends where it is long enough. If the polygon is
    /// too small for the margin, its centroid.
    pub fn project_inside(&self, p: Vector2<f64>, margin: f64) -> Vector2<f64> {
        let v = self.vertices();
        match v.len() {
            0 => p,
            1 => v[0],
            2 => {
                let (a, b) = (v[0], v[1]);
                let len = (b - a).norm();
                if len <= 2.0 * margin {
                    return (a + b) * 0.5;
                }
                let dir = (b - a) / len;
                let s = (p - a).dot(&dir).clamp(margin, len - margin);
                a + dir * s
            }
            _ => {
                if self.inner_distance(p) >= margin {
                    return p;
                }
                match self.shrunk(margin) {
                    Some(inner) => inner.nearest_on_boundary(p),
                    None => self.centroid(),
                }
            }
        }
    }

    fn centroid(&self) -> Vector2<f64> {
        let v = self.vertices();
        v.iter().sum::<Vector2<f64>>() / v.len().max(1) as f64
    }

    /// The polygon with every edge moved `margin` inwards, if it still has area.
    fn shrunk(&self, margin: f64) -> Option<ConvexPolygon> {
        let v = self.vertices();
        let n = v.len();
        let mut out = [Vector2::zeros(); MAX_VERTICES];
        // Each new vertex is where the offset lines of the two edges meeting at it cross.
        for i in 0..n {
            let prev = v[(i + n - 1) % n];
            let cur = v[i];
            let next = v[(i + 1) % n];
            let e1 = (cur - prev).normalize();
            let e2 = (next - cur).normalize();
            let n1 = Vector2::new(-e1.y, e1.x);
            let n2 = Vector2::new(-e2.y, e2.x);
            let p1 = prev + n1 * margin;
            let p2 = cur + n2 * margin;
            let denom = e1.perp(&e2);
            if denom.abs() < 1e-12 {
                return None;
            }
            let t = (p2 - p1).perp(&e2) / denom;
            out[i] = p1 + e1 * t;
        }
        let inner = ConvexPolygon { vertices: out, len: n };
        // Too much margin turns the offset polygon inside out.
        (inner.area() > 1e-12 && (0..n).all(|i| inner.inner_distance(out[i]) > -1e-9 && self.inner_distance(out[i]) >= margin - 1e-9)).then_some(inner)
    }

    fn nearest_on_boundary(&self, p: Vector2<f64>) -> Vector2<f64> {
        let v = self.vertices();
        let mut best = v[0];
        let mut best_d = f64::INFINITY;
        for i in 0..v.len() {
            let a = v[i];
            let b = v[(i + 1) % v.len()];
            let e = b - a;
            let s = ((p - a).dot(&e) / e.norm_squared().max(1e-24)).clamp(0.0, 1.0);
            let q = a + e * s;
            let d = (q - p).norm_squared();
            if d < best_d {
                best_d = d;
                best = q;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> ConvexPolygon {
        ConvexPolygon::hull(&[Vector2::new(1.0, 1.0), Vector2::new(-1.0, 1.0), Vector2::new(-1.0, -1.0), Vector2::new(1.0, -1.0), Vector2::new(0.0, 0.0)])
    }

    #[test]
    fn the_hull_drops_interior_points_and_runs_counter_clockwise() {
        let s = square();
        assert_eq!(s.vertices().len(), 4);
        assert!((s.area() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn points_are_kept_a_margin_inside() {
        let s = square();
        assert_eq!(s.project_inside(Vector2::new(0.2, 0.1), 0.1), Vector2::new(0.2, 0.1));
        let q = s.project_inside(Vector2::new(3.0, 0.5), 0.1);
        assert!((q - Vector2::new(0.9, 0.5)).norm() < 1e-12, "{q}");
        let q = s.project_inside(Vector2::new(3.0, 3.0), 0.1);
        assert!((q - Vector2::new(0.9, 0.9)).norm() < 1e-12, "{q}");
        assert!((s.project_inside(Vector2::new(3.0, 3.0), 5.0) - Vector2::zeros()).norm() < 1e-12, "too small: centroid");
    }

    #[test]
    fn a_segment_support_projects_onto_the_segment() {
        let seg = ConvexPolygon::hull(&[Vector2::new(0.5, 0.2), Vector2::new(-0.5, -0.2)]);
        // The nearest point of the line y = 0.4 x to (0, 1) is x = 0.4 / 1.16.
        let q = seg.project_inside(Vector2::new(0.0, 1.0), 0.04);
        assert!((q - Vector2::new(0.4 / 1.16, 0.16 / 1.16)).norm() < 1e-12, "{q}");
        let end = seg.project_inside(Vector2::new(5.0, 2.0), 0.04);
        assert!((end - Vector2::new(0.5, 0.2)).norm() > 0.039 && (end - Vector2::new(0.5, 0.2)).norm() < 0.041);
    }
}
