//! PCD, the Point Cloud Library's format: reading v0.7 (and v0.5/v0.6 headers), writing binary.
//!
//! **Header.** Text lines `KEY values`, `#` comments, ending with `DATA`: `VERSION` (ignored),
//! `FIELDS` (v0.5: `COLUMNS`), `SIZE` (default 4), `TYPE` (`F`, `U`, `I`; default `F`),
//! `COUNT` (default 1), `WIDTH` (default `POINTS`), `HEIGHT` (default 1), `VIEWPOINT`
//! (`tx ty tz qw qx qy qz`), `POINTS` (default `WIDTH x HEIGHT`, and must equal it).
//!
//! **Body**, after the `DATA` line:
//! - `ascii`: one point per line, every field's values in header order (`nan` allowed);
//! - `binary`: points one after another, little-endian, fields in header order;
//! - `binary_compressed`: u32 compressed size, u32 uncompressed size (little-endian), then an
//!   LZF stream whose output is field by field: all points' first field, then all the second...
//!   (each field's block `POINTS x SIZE x COUNT` bytes).
//!
//! Fields may come in any order; x, y, z must be one value each (`COUNT 1`) of type `F` (4 or
//! 8 bytes), `U` or `I` (1, 2, 4 or 8); every other field is skipped.

use std::path::Path;

use shared_types::Pose;

use super::error::{CloudReadError, CloudWriteError};
use super::lzf;
use super::scalar::{Endian, Scalar};
use super::{lines, CloudFormat, LoadedCloud, PointSink, IN_MEMORY};

/// How far a viewpoint quaternion's norm may be from 1 (files print it with few digits); the
/// reader normalises it, the writer refuses beyond this.
const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// Reads PCD from memory (errors name the file `<bytes>`).
pub fn read_pcd_bytes(bytes: &[u8]) -> Result<LoadedCloud, CloudReadError> {
    read(bytes).map_err(|e| e.in_file(Path::new(IN_MEMORY)))
}

/// Reads PCD; errors name no file yet.
pub(crate) fn read(bytes: &[u8]) -> Result<LoadedCloud, CloudReadError> {
    let header = parse_header(bytes)?;
    let layout = Layout::new(&header.fields)?;
    let body = bytes.get(header.data_offset..).unwrap_or_default();
    let (sink, format) = match header.data {
        DataKind::Ascii => (read_ascii(body, header.data_line, header.points, &layout)?, CloudFormat::PcdAscii),
        DataKind::Binary => (read_binary(body, header.data_line, header.points, &layout)?, CloudFormat::PcdBinary),
        DataKind::BinaryCompressed => (read_compressed(body, header.data_line, header.points, &layout)?, CloudFormat::PcdBinaryCompressed),
    };
    Ok(sink.finish(header.viewpoint, format))
}

/// The body's encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DataKind {
    Ascii,
    Binary,
    BinaryCompressed,
}

/// One field as the header declares it.
#[derive(Debug, Clone)]
struct Field {
    name: String,
    size: usize,
    ty: String,
    count: usize,
}

/// A parsed, consistent header.
#[derive(Debug)]
struct Header {
    fields: Vec<Field>,
    points: usize,
    viewpoint: Option<Pose>,
    data: DataKind,
    /// Line of `DATA`, from 1.
    data_line: usize,
    /// First byte of the body.
    data_offset: usize,
}

/// A header line's values with the line they were on.
type Values = Option<(usize, Vec<String>)>;

/// The header's lines as read, before they are checked against each other.
#[derive(Debug, Default)]
struct RawHeader {
    fields: Values,
    sizes: Values,
    types: Values,
    counts: Values,
    width: Values,
    height: Values,
    points: Values,
    viewpoint: Values,
}

/// Reads the header up to and including its `DATA` line.
fn parse_header(bytes: &[u8]) -> Result<Header, CloudReadError> {
    let mut raw = RawHeader::default();
    let (mut pos, mut line) = (0, 0);
    while pos < bytes.len() {
        line += 1;
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |i| pos + i);
        let text = std::str::from_utf8(&bytes[pos..end]).map_err(|_| CloudReadError::header(line, "not text: is the header cut short before its DATA line?"))?;
        pos = (end + 1).min(bytes.len());
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let mut words = text.split_ascii_whitespace();
        let key = words.next().unwrap_or_default();
        let values: Vec<String> = words.map(str::to_string).collect();
        if key == "DATA" {
            let kind = values.first().map(String::as_str).unwrap_or_default();
            let data = match kind.to_ascii_lowercase().as_str() {
                "ascii" => DataKind::Ascii,
                "binary" => DataKind::Binary,
                "binary_compressed" => DataKind::BinaryCompressed,
                _ => return Err(CloudReadError::unknown_kind(line, kind)),
            };
            return raw.finish(data, line, pos);
        }
        raw.set(key, line, values)?;
    }
    Err(CloudReadError::header(line, "the header ends before its DATA line"))
}

impl RawHeader {
    /// Records one header line.
    fn set(&mut self, key: &str, line: usize, values: Vec<String>) -> Result<(), CloudReadError> {
        let slot = match key {
            "VERSION" => return Ok(()),
            "FIELDS" | "COLUMNS" => &mut self.fields,
            "SIZE" => &mut self.sizes,
            "TYPE" => &mut self.types,
            "COUNT" => &mut self.counts,
            "WIDTH" => &mut self.width,
            "HEIGHT" => &mut self.height,
            "POINTS" => &mut self.points,
            "VIEWPOINT" => &mut self.viewpoint,
            _ => return Err(CloudReadError::header(line, format!("unknown header line `{key}`"))),
        };
        if let Some((first, _)) = slot {
            return Err(CloudReadError::header(line, format!("a second {key} line (the first is line {first})")));
        }
        *slot = Some((line, values));
        Ok(())
    }

    /// Checks the lines against each other: the header.
    fn finish(self, data: DataKind, data_line: usize, data_offset: usize) -> Result<Header, CloudReadError> {
        let points = self.point_count(data_line)?;
        let (_, names) = self.fields.ok_or_else(|| CloudReadError::header(data_line, "no FIELDS line before DATA"))?;
        if names.is_empty() {
            return Err(CloudReadError::header(data_line, "FIELDS names no field"));
        }
        let n = names.len();
        let sizes = per_field(self.sizes, n, "SIZE", "4")?;
        let types = per_field(self.types, n, "TYPE", "F")?;
        let counts = per_field(self.counts, n, "COUNT", "1")?;
        let mut fields = Vec::with_capacity(n);
        for (i, name) in names.into_iter().enumerate() {
            let (size_line, size) = &sizes[i];
            let size = positive(size, *size_line, "SIZE")?;
            let (count_line, count) = &counts[i];
            let count = positive(count, *count_line, "COUNT")?;
            let ty = types[i].1.clone();
            if !matches!(ty.as_str(), "F" | "U" | "I") {
                return Err(CloudReadError::unsupported_type(&name, ty));
            }
            fields.push(Field { name, size, ty, count });
        }
        let viewpoint = self.viewpoint.map(|(line, v)| viewpoint(line, &v)).transpose()?;
        Ok(Header { fields, points, viewpoint, data, data_line, data_offset })
    }

    /// POINTS, WIDTH and HEIGHT, each defaulted from the others, and checked to agree.
    fn point_count(&self, data_line: usize) -> Result<usize, CloudReadError> {
        let number = |v: &Values, key: &str| -> Result<Option<u64>, CloudReadError> {
            v.as_ref().map(|(line, vals)| single_number(*line, key, vals)).transpose()
        };
        let (points, width, height) = (number(&self.points, "POINTS")?, number(&self.width, "WIDTH")?, number(&self.height, "HEIGHT")?);
        let width = width.or(points).ok_or_else(|| CloudReadError::header(data_line, "neither WIDTH nor POINTS before DATA"))?;
        let grid = width.checked_mul(height.unwrap_or(1)).ok_or_else(|| CloudReadError::header(data_line, "WIDTH x HEIGHT overflows"))?;
        let points = points.unwrap_or(grid);
        if points != grid {
            return Err(CloudReadError::count("POINTS vs WIDTH x HEIGHT", points, grid));
        }
        usize::try_from(points).map_err(|_| CloudReadError::header(data_line, format!("POINTS {points} is more than this machine can address")))
    }
}

/// A per-field line's values (each with its line), or the default for every field.
fn per_field(v: Values, n: usize, key: &str, default: &str) -> Result<Vec<(usize, String)>, CloudReadError> {
    match v {
        None => Ok(vec![(0, default.to_string()); n]),
        Some((line, vals)) if vals.len() == n => Ok(vals.into_iter().map(|s| (line, s)).collect()),
        Some((line, vals)) => Err(CloudReadError::header(line, format!("{key} has {} values for {n} fields", vals.len()))),
    }
}

/// A SIZE or COUNT value: a whole number, at least 1.
fn positive(s: &str, line: usize, key: &str) -> Result<usize, CloudReadError> {
    match s.parse::<usize>() {
        Ok(v) if v > 0 => Ok(v),
        _ => Err(CloudReadError::header(line, format!("{key} value `{s}` is not a whole number of at least 1"))),
    }
}

/// The one whole number of a WIDTH, HEIGHT or POINTS line.
fn single_number(line: usize, key: &str, vals: &[String]) -> Result<u64, CloudReadError> {
    match vals {
        [v] => v.parse::<u64>().map_err(|_| CloudReadError::header(line, format!("{key} `{v}` is not a whole number"))),
        _ => Err(CloudReadError::header(line, format!("{key} needs one value, has {}", vals.len()))),
    }
}

/// `VIEWPOINT tx ty tz qw qx qy qz` as a pose, the quaternion normalised.
fn viewpoint(line: usize, vals: &[String]) -> Result<Pose, CloudReadError> {
    let v: Vec<f64> = vals.iter().map(|s| s.parse::<f64>()).collect::<Result<_, _>>().map_err(|_| CloudReadError::header(line, "VIEWPOINT values are not numbers"))?;
    let &[tx, ty, tz, qw, qx, qy, qz] = v.as_slice() else {
        return Err(CloudReadError::header(line, format!("VIEWPOINT needs 7 values (tx ty tz qw qx qy qz), has {}", v.len())));
    };
    if !v.iter().all(|x| x.is_finite()) {
        return Err(CloudReadError::header(line, "VIEWPOINT has a value that is not finite"));
    }
    let norm = (qw * qw + qx * qx + qy * qy + qz * qz).sqrt();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(CloudReadError::header(line, format!("VIEWPOINT quaternion has norm {norm}, not 1")));
    }
    // A quaternion that is unit to rounding keeps its bits (what write_pcd wrote reads back).
    let k = if (norm - 1.0).abs() > 4.0 * f64::EPSILON { 1.0 / norm } else { 1.0 };
    Ok(Pose { position_m: [tx, ty, tz], orientation_xyzw: [qx * k, qy * k, qz * k, qw * k] })
}

/// Where x, y and z are in a point.
#[derive(Debug, Clone, Copy)]
struct Coord {
    scalar: Scalar,
    /// Byte offset in a binary point (and, times POINTS, of the field's compressed block).
    offset: usize,
    /// Index of its value in an ascii line.
    token: usize,
}

/// The layout of x, y, z in a point of the header's fields.
#[derive(Debug)]
struct Layout {
    coords: [Coord; 3],
    point_bytes: usize,
    tokens: usize,
}

impl Layout {
    fn new(fields: &[Field]) -> Result<Layout, CloudReadError> {
        let mut found: [Option<Coord>; 3] = [None; 3];
        let (mut offset, mut token) = (0usize, 0usize);
        for f in fields {
            if let Some(k) = ["x", "y", "z"].iter().position(|&c| c == f.name) {
                if found[k].is_some() {
                    return Err(CloudReadError::unsupported_field(&f.name, "named twice in FIELDS"));
                }
                if f.count != 1 {
                    return Err(CloudReadError::unsupported_field(&f.name, format!("COUNT {}: a coordinate is one value per point", f.count)));
                }
                let scalar = Scalar::from_pcd(&f.ty, f.size).ok_or_else(|| CloudReadError::unsupported_type(&f.name, format!("{} {}", f.ty, f.size)))?;
                found[k] = Some(Coord { scalar, offset, token });
            }
            let bytes = f.size.checked_mul(f.count).ok_or_else(|| CloudReadError::unsupported_field(&f.name, "SIZE x COUNT overflows"))?;
            offset = offset.checked_add(bytes).ok_or_else(|| CloudReadError::unsupported_field(&f.name, "the point size overflows"))?;
            token = token.saturating_add(f.count);
        }
        let coord = |k: usize, name: &'static str| found[k].ok_or(CloudReadError::missing_field(name));
        Ok(Layout { coords: [coord(0, "x")?, coord(1, "y")?, coord(2, "z")?], point_bytes: offset, tokens: token })
    }

    /// POINTS x point size, bytes.
    fn body_bytes(&self, points: usize, data_line: usize) -> Result<usize, CloudReadError> {
        points.checked_mul(self.point_bytes).ok_or_else(|| CloudReadError::header(data_line, format!("POINTS {points} x {} bytes a point overflows", self.point_bytes)))
    }
}

/// `DATA ascii`: one point per non-blank line, exactly the fields' values.
fn read_ascii(body: &[u8], data_line: usize, points: usize, layout: &Layout) -> Result<PointSink, CloudReadError> {
    // The shortest point line is "0 0 0\n".
    let mut sink = PointSink::with_capacity(points, body.len() / 6 + 1);
    let mut rows = 0u64;
    for (k, raw) in lines(body) {
        let line = data_line + k;
        let text = std::str::from_utf8(raw).map_err(|_| CloudReadError::parse(line, "not text"))?;
        if text.trim().is_empty() {
            continue;
        }
        rows += 1;
        if sink.seen() == points {
            continue;
        }
        let mut p = [0f32; 3];
        let mut n = 0;
        for (i, tok) in text.split_ascii_whitespace().enumerate() {
            n += 1;
            if let Some(c) = layout.coords.iter().position(|c| c.token == i) {
                p[c] = tok.parse::<f32>().map_err(|_| CloudReadError::parse(line, format!("`{tok}` is not a number ({})", ["x", "y", "z"][c])))?;
            }
        }
        if n != layout.tokens {
            return Err(CloudReadError::parse(line, format!("{n} values, the fields declare {}", layout.tokens)));
        }
        sink.push(p);
    }
    if rows != points as u64 {
        return Err(CloudReadError::count("ascii PCD point lines", points as u64, rows));
    }
    Ok(sink)
}

/// `DATA binary`: `POINTS` points of `point_bytes` each.
fn read_binary(body: &[u8], data_line: usize, points: usize, layout: &Layout) -> Result<PointSink, CloudReadError> {
    let need = layout.body_bytes(points, data_line)?;
    if body.len() < need {
        return Err(CloudReadError::truncated("binary PCD points", need as u64, body.len()));
    }
    let mut sink = PointSink::with_capacity(points, points);
    for point in body[..need].chunks_exact(layout.point_bytes) {
        let mut p = [0f32; 3];
        for (v, c) in p.iter_mut().zip(&layout.coords) {
            *v = c.scalar.read_f32(&point[c.offset..], Endian::Little).ok_or_else(|| CloudReadError::truncated("binary PCD point", need as u64, body.len()))?;
        }
        sink.push(p);
    }
    Ok(sink)
}

/// `DATA binary_compressed`: the two sizes, the LZF stream, the fields' blocks.
fn read_compressed(body: &[u8], data_line: usize, points: usize, layout: &Layout) -> Result<PointSink, CloudReadError> {
    let size_at = |k: usize| body.get(k..k + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let (Some(compressed), Some(uncompressed)) = (size_at(0), size_at(4)) else {
        return Err(CloudReadError::truncated("binary_compressed sizes", 8, body.len()));
    };
    let stream = body.get(8..8 + compressed).ok_or_else(|| CloudReadError::truncated("binary_compressed LZF stream", 8 + compressed as u64, body.len()))?;
    let need = layout.body_bytes(points, data_line)?;
    if uncompressed != need {
        return Err(CloudReadError::count("binary_compressed uncompressed bytes vs POINTS x point size", need as u64, uncompressed as u64));
    }
    let data = lzf::decompress(stream, need).map_err(|what| CloudReadError::Decompress { path: Default::default(), what })?;
    let mut sink = PointSink::with_capacity(points, points);
    // Field by field: a field at byte `offset` of a point has its block at `offset x POINTS`.
    let blocks: [(Scalar, &[u8]); 3] = layout.coords.map(|c| (c.scalar, data.get(c.offset * points..).unwrap_or_default()));
    for i in 0..points {
        let mut p = [0f32; 3];
        for (v, (scalar, block)) in p.iter_mut().zip(&blocks) {
            let at = block.get(i * scalar.size()..).unwrap_or_default();
            *v = scalar.read_f32(at, Endian::Little).ok_or_else(|| CloudReadError::truncated("binary_compressed field block", need as u64, data.len()))?;
        }
        sink.push(p);
    }
    Ok(sink)
}

/// Writes `points` as binary PCD (x y z, `F` 4) with `viewpoint` (none: the identity, PCD's
/// default) to `path`. Non-finite points are written as they are (PCD keeps NaN).
pub fn write_pcd(path: &Path, points: &[[f32; 3]], viewpoint: Option<&Pose>) -> Result<(), CloudWriteError> {
    let bytes = write_pcd_bytes(points, viewpoint)?;
    std::fs::write(path, bytes).map_err(|source| CloudWriteError::Io { path: path.to_path_buf(), source })
}

/// The bytes [`write_pcd`] writes.
pub fn write_pcd_bytes(points: &[[f32; 3]], viewpoint: Option<&Pose>) -> Result<Vec<u8>, CloudWriteError> {
    let v = viewpoint.copied().unwrap_or(Pose::IDENTITY);
    let [tx, ty, tz] = v.position_m;
    let [qx, qy, qz, qw] = v.orientation_xyzw;
    if ![tx, ty, tz, qx, qy, qz, qw].iter().all(|x| x.is_finite()) {
        return Err(CloudWriteError::Viewpoint { what: format!("{v:?} has a value that is not finite") });
    }
    let norm = (qw * qw + qx * qx + qy * qy + qz * qz).sqrt();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(CloudWriteError::Viewpoint { what: format!("quaternion has norm {norm}, not 1") });
    }
    let n = points.len();
    // `{}` prints the shortest text that parses back to the same f64.
    let header = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT {tx} {ty} {tz} {qw} {qx} {qy} {qz}\nPOINTS {n}\nDATA binary\n"
    );
    let mut out = Vec::with_capacity(header.len() + 12 * n);
    out.extend_from_slice(header.as_bytes());
    for p in points {
        for v in p {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(out)
}

#[cfg(test)]
#[path = "pcd_tests.rs"]
mod tests;
