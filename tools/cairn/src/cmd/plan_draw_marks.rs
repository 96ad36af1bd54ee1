//! The marks drawn over the regions: footstep dots, each foot's track, step numbers, poses.

use super::{PlanImage, QUADRANT_COLOURS};

/// Dot radius, pixels: about 2.5 cm at 100 px/m, never under 3 pixels.
fn dot_radius(image: &PlanImage) -> f64 {
    (0.025 * image.pixels_per_m).max(3.0)
}

/// Each foot's touchdowns joined in order, then the dots and their indices on top.
pub(super) fn draw_steps(image: &mut PlanImage, steps: &[(u8, [f64; 3])]) {
    let colour = |q: u8| QUADRANT_COLOURS[usize::from(q) % QUADRANT_COLOURS.len()];
    for q in 0..4u8 {
        let track: Vec<(f64, f64)> = steps.iter().filter(|(s, _)| *s == q).map(|(_, p)| image.to_pixel(p[0], p[1])).collect();
        for w in track.windows(2) {
            line(image, w[0], w[1], colour(q));
        }
    }
    let r = dot_radius(image);
    for (i, (q, p)) in steps.iter().enumerate() {
        let c = image.to_pixel(p[0], p[1]);
        disc(image, c, r + 1.0, [0, 0, 0]);
        disc(image, c, r, colour(*q));
        number(image, (c.0 + r + 2.0, c.1 - r - 2.0), i);
    }
}

/// A ring with a tick along the heading, for a body pose (x, y, yaw).
pub(super) fn draw_pose(image: &mut PlanImage, pose: [f64; 3], colour: [u8; 3]) {
    let c = image.to_pixel(pose[0], pose[1]);
    let r = (0.12 * image.pixels_per_m).max(6.0);
    let n = (r * 8.0).ceil() as usize;
    for i in 0..n {
        let a = i as f64 / n as f64 * std::f64::consts::TAU;
        thick(image, (c.0 + r * a.cos(), c.1 - r * a.sin()), colour);
    }
    let (s, co) = pose[2].sin_cos();
    // Image y points down: world +y is pixel -y.
    line(image, c, (c.0 + 2.0 * r * co, c.1 - 2.0 * r * s), colour);
}

/// A 2-pixel-wide segment between pixel positions.
fn line(image: &mut PlanImage, a: (f64, f64), b: (f64, f64), colour: [u8; 3]) {
    let n = ((b.0 - a.0).hypot(b.1 - a.1).ceil() as usize).clamp(1, 100_000);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        thick(image, (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)), colour);
    }
}

fn thick(image: &mut PlanImage, p: (f64, f64), colour: [u8; 3]) {
    let (x, y) = (p.0.floor() as i64, p.1.floor() as i64);
    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        image.put(x + dx, y + dy, colour);
    }
}

fn disc(image: &mut PlanImage, c: (f64, f64), r: f64, colour: [u8; 3]) {
    let reach = r.ceil() as i64;
    let (cx, cy) = (c.0.floor() as i64, c.1.floor() as i64);
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            let (x, y) = (cx + dx, cy + dy);
            if (x as f64 + 0.5 - c.0).hypot(y as f64 + 0.5 - c.1) <= r {
                image.put(x, y, colour);
            }
        }
    }
}

/// Digits 0-9 in a 3 x 5 pixel font, one row of 3 bits per entry, top row first.
const DIGITS: [[u8; 5]; 10] = [
    [7, 5, 5, 5, 7],
    [2, 6, 2, 2, 7],
    [7, 1, 7, 4, 7],
    [7, 1, 7, 1, 7],
    [5, 5, 7, 1, 1],
    [7, 4, 7, 1, 7],
    [7, 4, 7, 5, 7],
    [7, 1, 1, 1, 1],
    [7, 5, 7, 5, 7],
    [7, 5, 7, 1, 7],
];

/// `value` in white with a black shadow, its bottom-left at pixel `at`, 2 pixels per font
/// pixel.
fn number(image: &mut PlanImage, at: (f64, f64), value: usize) {
    let (x0, y0) = (at.0.round() as i64, at.1.round() as i64 - 10);
    let mut pixels = Vec::new();
    for (k, ch) in value.to_string().bytes().enumerate() {
        let glyph = DIGITS[usize::from(ch - b'0')];
        for (row, bits) in glyph.iter().enumerate() {
            for col in (0..3).filter(|c| bits & (4 >> c) != 0) {
                pixels.push((x0 + 8 * k as i64 + 2 * col, y0 + 2 * row as i64));
            }
        }
    }
    // Shadows first, so no shadow covers a neighbour's white.
    for (offset, colour) in [(1, [0, 0, 0]), (0, [255, 255, 255])] {
        for &(x, y) in &pixels {
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                image.put(x + dx + offset, y + dy + offset, colour);
            }
        }
    }
}
