//! Point-cloud files: reading PCD, PLY and XYZ into points, writing PCD.
//!
//! Owns the file formats only: what a file holds becomes a [`LoadedCloud`] (x, y, z of every
//! finite point, how many were not finite, the PCD viewpoint); nothing here filters or
//! transforms the points. [`read_cloud`] picks the reader by the extension:
//! - `.pcd` ([`pcd`]): PCD v0.7 (v0.5/v0.6 headers too), `DATA ascii`, `binary` and
//!   `binary_compressed` (LZF, [`lzf`]), fields of any type and order;
//! - `.ply` ([`ply`]): ascii, binary little- and big-endian, the `vertex` element's x, y, z;
//! - `.xyz` ([`xyz`]): one `x y z` per line.
//!
//! [`write_pcd`] writes binary PCD (x y z as `F` 4), which every PCD reader reads.
//!
//! Written by hand, not taken from a crate: `pcd-rs` declares no licence and pulls `regex`,
//! `ply-rs` is unmaintained since 2018 and the `lzf` crate is deprecated. Bad files are errors
//! ([`CloudReadError`], one variant per cause), never panics: every length in a header is checked
//! against the bytes there before anything is read or allocated.

pub mod error;
pub mod lzf;
pub mod pcd;
pub mod ply;
mod scalar;
pub mod xyz;

use std::path::Path;

use shared_types::Pose;

pub use error::{CloudReadError, CloudWriteError};
pub use pcd::{read_pcd_bytes, write_pcd, write_pcd_bytes};
pub use ply::read_ply_bytes;
pub use xyz::read_xyz_str;

/// The file format and body encoding a cloud was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    /// PCD, `DATA ascii`.
    PcdAscii,
    /// PCD, `DATA binary`.
    PcdBinary,
    /// PCD, `DATA binary_compressed` (LZF, field by field).
    PcdBinaryCompressed,
    /// PLY, `format ascii`.
    PlyAscii,
    /// PLY, `format binary_little_endian`.
    PlyBinaryLittleEndian,
    /// PLY, `format binary_big_endian`.
    PlyBinaryBigEndian,
    /// Text, one point per line.
    Xyz,
}

/// What a cloud file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedCloud {
    /// x, y, z of every finite point, in the file's order and frame, m (as the file stores them).
    pub points: Vec<[f32; 3]>,
    /// Points dropped because a coordinate was NaN or infinite (stereo or LIDAR returns that
    /// failed; an organised PCD keeps them as NaN).
    pub non_finite: usize,
    /// PCD's `VIEWPOINT` (`tx ty tz qw qx qy qz`, the sensor's pose in the cloud's frame), the
    /// quaternion normalised; `None` when the file has none (PLY, XYZ, older PCD).
    pub viewpoint: Option<Pose>,
    /// Format and encoding.
    pub format: CloudFormat,
}

/// Reads a cloud file, the format chosen by its extension (`.pcd`, `.ply`, `.xyz`, any case).
pub fn read_cloud(path: &Path) -> Result<LoadedCloud, CloudReadError> {
    let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let reader: fn(&[u8]) -> Result<LoadedCloud, CloudReadError> = match extension.as_str() {
        "pcd" => pcd::read,
        "ply" => ply::read,
        "xyz" => xyz::read,
        _ => {
            let extension = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
            return Err(CloudReadError::UnknownExtension { path: path.to_path_buf(), extension });
        }
    };
    let bytes = std::fs::read(path).map_err(|source| CloudReadError::Io { path: path.to_path_buf(), source })?;
    reader(&bytes).map_err(|e| e.in_file(path))
}

/// The name errors of the `read_*_bytes` functions give as the file.
pub(crate) const IN_MEMORY: &str = "<bytes>";

/// Points as they are read: the finite ones kept, the others counted.
#[derive(Debug, Default)]
pub(crate) struct PointSink {
    points: Vec<[f32; 3]>,
    non_finite: usize,
}

impl PointSink {
    /// Room for `n` points, at most `cap` of them reserved (a header's count is not trusted
    /// with an allocation before the body is seen to hold that much).
    pub(crate) fn with_capacity(n: usize, cap: usize) -> Self {
        PointSink { points: Vec::with_capacity(n.min(cap)), non_finite: 0 }
    }

    /// Keeps `p` if finite, counts it otherwise.
    pub(crate) fn push(&mut self, p: [f32; 3]) {
        if p.iter().all(|v| v.is_finite()) {
            self.points.push(p);
        } else {
            self.non_finite += 1;
        }
    }

    /// Points seen so far, finite or not.
    pub(crate) fn seen(&self) -> usize {
        self.points.len() + self.non_finite
    }

    /// The cloud.
    pub(crate) fn finish(self, viewpoint: Option<Pose>, format: CloudFormat) -> LoadedCloud {
        LoadedCloud { points: self.points, non_finite: self.non_finite, viewpoint, format }
    }
}

/// The byte range of each line of `bytes` (without the `\n`), with its number from 1.
pub(crate) fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let body = bytes.strip_suffix(b"\n").unwrap_or(bytes);
    let mut it = body.split(|&b| b == b'\n').enumerate().map(|(i, l)| (i + 1, l.strip_suffix(b"\r").unwrap_or(l)));
    // An empty input has no lines (split would give one empty line).
    let empty = bytes.is_empty();
    std::iter::from_fn(move || if empty { None } else { it.next() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_and_missing_extensions_are_named() {
        for (name, ext) in [("cloud.las", "las"), ("cloud", ""), ("c.PCD.gz", "gz")] {
            match read_cloud(Path::new(name)) {
                Err(CloudReadError::UnknownExtension { path, extension }) => {
                    assert_eq!((path.as_path(), extension.as_str()), (Path::new(name), ext));
                }
                other => panic!("{name}: {other:?}"),
            }
        }
        let e = read_cloud(Path::new("scan.LAS")).unwrap_err().to_string();
        assert!(e.contains("scan.LAS") && e.contains("`LAS`"), "{e}");
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let e = read_cloud(Path::new("/nonexistent/cairn/cloud.pcd")).unwrap_err();
        assert!(matches!(&e, CloudReadError::Io { path, .. } if path == Path::new("/nonexistent/cairn/cloud.pcd")), "{e:?}");
        assert!(e.to_string().contains("/nonexistent/cairn/cloud.pcd"));
    }

    #[test]
    fn lines_are_numbered_and_lose_their_line_ends() {
        let got: Vec<(usize, &[u8])> = lines(b"a\r\nb\n\nc").collect();
        assert_eq!(got, vec![(1, &b"a"[..]), (2, b"b"), (3, b""), (4, b"c")]);
        assert_eq!(lines(b"a\n").count(), 1);
        assert_eq!(lines(b"").count(), 0);
    }

    #[test]
    fn the_sink_keeps_finite_points_and_counts_the_rest() {
        let mut s = PointSink::with_capacity(usize::MAX, 4);
        for p in [[1.0, 2.0, 3.0], [f32::NAN, 0.0, 0.0], [0.0, f32::INFINITY, 0.0], [4.0, 5.0, 6.0]] {
            s.push(p);
        }
        assert_eq!(s.seen(), 4);
        let c = s.finish(None, CloudFormat::Xyz);
        assert_eq!((c.points, c.non_finite), (vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], 2));
    }
}
