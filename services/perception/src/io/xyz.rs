//! XYZ text clouds: one point per line, `x y z` separated by spaces, tabs or commas; further
//! columns (intensity, colour) are ignored; `#` starts a comment; blank lines are skipped.

use std::path::Path;

use super::error::CloudReadError;
use super::{lines, CloudFormat, LoadedCloud, PointSink, IN_MEMORY};

/// Reads an XYZ cloud from text (errors name the file `<bytes>`).
pub fn read_xyz_str(text: &str) -> Result<LoadedCloud, CloudReadError> {
    read(text.as_bytes()).map_err(|e| e.in_file(Path::new(IN_MEMORY)))
}

/// Reads XYZ; errors name no file yet.
pub(crate) fn read(bytes: &[u8]) -> Result<LoadedCloud, CloudReadError> {
    let mut sink = PointSink::with_capacity(0, 0);
    for (line, raw) in lines(bytes) {
        let text = std::str::from_utf8(raw).map_err(|_| CloudReadError::parse(line, "not text"))?;
        let text = text.split('#').next().unwrap_or_default();
        let mut columns = text.split([' ', '\t', ',']).filter(|c| !c.is_empty());
        let mut p = [0f32; 3];
        for (k, v) in p.iter_mut().enumerate() {
            match columns.next() {
                Some(c) => *v = c.parse::<f32>().map_err(|_| CloudReadError::parse(line, format!("`{c}` is not a number ({})", ["x", "y", "z"][k])))?,
                None if k == 0 => break,
                None => return Err(CloudReadError::parse(line, format!("{k} values, a point needs x y z"))),
            }
        }
        if text.split([' ', '\t', ',']).any(|c| !c.is_empty()) {
            sink.push(p);
        }
    }
    Ok(sink.finish(None, CloudFormat::Xyz))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separators_comments_blank_lines_and_extra_columns() {
        let c = read_xyz_str("# a scan\n1 2 3\n\n4\t5\t6 99 100\n  7,8,9 # tail\r\n1.5, -2.5e-1 ,3\n\t\n").unwrap();
        assert_eq!(c.points, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0], [1.5, -0.25, 3.0]]);
        assert_eq!((c.non_finite, c.viewpoint, c.format), (0, None, CloudFormat::Xyz));
    }

    #[test]
    fn nan_points_are_counted_not_kept() {
        let c = read_xyz_str("nan 0 0\n1 1 1\n0 inf 0\n").unwrap();
        assert_eq!((c.points, c.non_finite), (vec![[1.0, 1.0, 1.0]], 2));
    }

    #[test]
    fn bad_lines_are_parse_errors_with_their_line() {
        for (text, line) in [("1 2 3\n4 5\n", 2), ("1 2 3\n\n# c\n1 x 3\n", 4), ("x y z\n", 1), ("1 2\n", 1)] {
            match read_xyz_str(text) {
                Err(CloudReadError::Parse { line: l, path, .. }) => assert_eq!((l, path.to_str()), (line, Some(IN_MEMORY)), "{text:?}"),
                other => panic!("{text:?}: {other:?}"),
            }
        }
        let e = read_xyz_str("1 2 3\n1 2 q\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("`q`") && e.contains("(z)"), "{e}");
    }

    #[test]
    fn an_empty_file_is_an_empty_cloud() {
        let c = read_xyz_str("").unwrap();
        assert!(c.points.is_empty() && c.non_finite == 0);
    }
}
