//! Tests of the PLY reader on files written here in the three encodings.

use proptest::prelude::*;

use super::*;

/// The vertex's x, y, z and a few points; z has one NaN.
fn points() -> Vec<[f32; 3]> {
    vec![[0.25, -1.5, 3.0], [1e-7, 2.5e6, -0.0], [-4.0, 0.1, f32::NAN], [7.0, 8.0, 9.5]]
}

/// A value of a PLY type in the file's encoding.
fn put(out: &mut Vec<u8>, text: &mut String, format: CloudFormat, ty: &str, v: f64) {
    let be = format == CloudFormat::PlyBinaryBigEndian;
    let bytes: Vec<u8> = match ty {
        "float" => if be { (v as f32).to_be_bytes().to_vec() } else { (v as f32).to_le_bytes().to_vec() },
        "double" => if be { v.to_be_bytes().to_vec() } else { v.to_le_bytes().to_vec() },
        "uchar" => vec![v as u8],
        "int" => if be { (v as i32).to_be_bytes().to_vec() } else { (v as i32).to_le_bytes().to_vec() },
        _ => panic!("no encoding for {ty} in the tests"),
    };
    if format == CloudFormat::PlyAscii {
        let s = if ty == "float" { (v as f32).to_string() } else { v.to_string() };
        *text += &(s.replace("NaN", "nan") + " ");
    } else {
        out.extend(bytes);
    }
}

/// A file with a camera element before the vertices (a list among its properties), vertex
/// properties out of order with a list among them, and faces after.
fn ply(format: CloudFormat, pts: &[[f32; 3]]) -> Vec<u8> {
    let kind = match format {
        CloudFormat::PlyAscii => "ascii",
        CloudFormat::PlyBinaryLittleEndian => "binary_little_endian",
        _ => "binary_big_endian",
    };
    let mut out = format!(
        "ply\nformat {kind} 1.0\ncomment made by the tests\nelement camera 2\nproperty float view_px\nproperty list uchar int extra\n\
         element vertex {}\nproperty float nx\nproperty double z\nproperty uchar red\nproperty float x\nproperty list uchar int adjacent\nproperty float y\n\
         obj_info a cloud\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n",
        pts.len()
    )
    .into_bytes();
    let mut text = String::new();
    let mut put = |ty: &str, v: f64, text: &mut String| put(&mut out, text, format, ty, v);
    for cam in 0..2 {
        put("float", 0.5, &mut text);
        put("uchar", f64::from(cam + 1), &mut text);
        (0..=cam).for_each(|k| put("int", f64::from(k), &mut text));
        text.push('\n');
    }
    for (i, p) in pts.iter().enumerate() {
        put("float", 1.0, &mut text);
        put("double", f64::from(p[2]), &mut text);
        put("uchar", 255.0, &mut text);
        put("float", f64::from(p[0]), &mut text);
        put("uchar", (i % 3) as f64, &mut text);
        (0..i % 3).for_each(|k| put("int", k as f64, &mut text));
        put("float", f64::from(p[1]), &mut text);
        text.push('\n');
    }
    for _ in 0..2 {
        put("uchar", 3.0, &mut text);
        (0..3).for_each(|k| put("int", f64::from(k), &mut text));
        text.push('\n');
    }
    if format == CloudFormat::PlyAscii {
        out.extend(text.into_bytes());
    }
    out
}

#[test]
fn ascii_little_and_big_endian_read_the_same_points() {
    let pts = points();
    let want: Vec<[u32; 3]> = pts.iter().filter(|p| p.iter().all(|v| v.is_finite())).map(|p| p.map(f32::to_bits)).collect();
    for format in [CloudFormat::PlyAscii, CloudFormat::PlyBinaryLittleEndian, CloudFormat::PlyBinaryBigEndian] {
        let c = read_ply_bytes(&ply(format, &pts)).unwrap();
        assert_eq!(c.points.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>(), want, "{format:?}");
        assert_eq!((c.non_finite, c.viewpoint, c.format), (1, None, format));
    }
}

#[test]
fn integer_coordinates_and_crlf_headers_read() {
    let mut bytes = b"ply\r\nformat binary_little_endian 1.0\r\nelement vertex 2\r\nproperty int x\r\nproperty short y\r\nproperty uint8 z\r\nend_header\r\n".to_vec();
    for (x, y, z) in [(-70_000i32, -2i16, 200u8), (5, 300, 0)] {
        bytes.extend(x.to_le_bytes());
        bytes.extend(y.to_le_bytes());
        bytes.push(z);
    }
    assert_eq!(read_ply_bytes(&bytes).unwrap().points, vec![[-70_000.0, -2.0, 200.0], [5.0, 300.0, 0.0]]);
}

#[test]
fn an_element_without_properties_costs_nothing_however_many() {
    let text = "ply\nformat binary_little_endian 1.0\nelement nothing 18446744073709551615\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    assert!(read_ply_bytes(text.as_bytes()).unwrap().points.is_empty());
}

const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

#[test]
fn header_faults_are_their_variants() {
    let read = |s: &str| read_ply_bytes(s.as_bytes()).unwrap_err();
    let e = read("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n");
    assert!(matches!(e, CloudReadError::MissingElement { element: "vertex", .. }), "{e:?}");
    let e = read("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
    assert!(matches!(e, CloudReadError::MissingField { field: "z", .. }), "{e:?}");
    let e = read("ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\nproperty float z\nend_header\n");
    assert!(matches!(&e, CloudReadError::UnsupportedField { field, .. } if field == "x"), "{e:?}");
    let e = read(&format!("ply\nformat ascii 1.0\nelement vertex 1\n{XYZ}property float16 w\nend_header\n"));
    assert!(matches!(&e, CloudReadError::UnsupportedType { field, ty, .. } if field == "w" && ty == "float16"), "{e:?}");
    let e = read(&format!("ply\nformat ascii 1.0\nelement vertex 1\n{XYZ}property list float int w\nend_header\n"));
    assert!(matches!(&e, CloudReadError::UnsupportedType { field, .. } if field == "w"), "{e:?}");
    let e = read(&format!("ply\nformat binary_middle_endian 1.0\nelement vertex 1\n{XYZ}end_header\n"));
    assert!(matches!(&e, CloudReadError::UnknownDataKind { line: 2, kind, .. } if kind == "binary_middle_endian"), "{e:?}");
    for (text, line) in [
        (format!("PLY\nformat ascii 1.0\nelement vertex 0\n{XYZ}end_header\n"), 1),
        (format!("ply\nformat ascii 1.0\nelement vertex 0\n{XYZ}"), 6),
        (format!("ply\nelement vertex 0\n{XYZ}end_header\n"), 6),
        (format!("ply\nformat ascii 1.0\n{XYZ}end_header\n"), 3),
        (format!("ply\nformat ascii 1.0\nelement vertex many\n{XYZ}end_header\n"), 3),
        (format!("ply\nformat ascii 1.0\nelement vertex 0\n{XYZ}property float\nend_header\n"), 7),
    ] {
        match read_ply_bytes(text.as_bytes()) {
            Err(CloudReadError::Header { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn short_bodies_are_truncated_or_short_of_vertices() {
    let pts = points();
    for format in [CloudFormat::PlyBinaryLittleEndian, CloudFormat::PlyBinaryBigEndian] {
        let bytes = ply(format, &pts);
        // Cut inside the vertices (the faces after them are 2 x 13 bytes).
        let e = read_ply_bytes(&bytes[..bytes.len() - 30]).unwrap_err();
        assert!(matches!(e, CloudReadError::Truncated { .. }), "{format:?}: {e:?}");
    }
    let e = read_ply_bytes(format!("ply\nformat ascii 1.0\nelement vertex 3\n{XYZ}end_header\n1 2 3\n4 5 6\n").as_bytes()).unwrap_err();
    assert!(matches!(e, CloudReadError::CountMismatch { declared: 3, found: 2, .. }), "{e:?}");
    let e = read_ply_bytes(format!("ply\nformat ascii 1.0\nelement vertex 2\n{XYZ}end_header\n1 2 3\n4 five 6\n").as_bytes()).unwrap_err();
    assert!(matches!(e, CloudReadError::Parse { line: 9, .. }), "{e:?}");
    assert!(e.to_string().starts_with("<bytes>: line 9: `five` is not a number (y)"), "{e}");
}

#[test]
fn cutting_a_binary_file_anywhere_is_an_error_not_a_panic() {
    let bytes = ply(CloudFormat::PlyBinaryBigEndian, &points());
    let header_end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    // Past the vertices only the faces are cut: those are not read.
    let vertices_end = bytes.len() - 26;
    for cut in 0..vertices_end {
        assert!(read_ply_bytes(&bytes[..cut]).is_err(), "cut at {cut} of {}", bytes.len());
    }
    assert!(header_end < vertices_end);
    assert_eq!(read_ply_bytes(&bytes[..vertices_end]).unwrap().points.len(), 3);
}

proptest::proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(3), ..ProptestConfig::default() })]

    /// Bytes overwritten anywhere (counts, types, list lengths, values) and the file cut, in
    /// the three encodings: an error or a cloud, never a panic.
    #[test]
    fn corrupting_a_ply_file_never_panics(
        which in 0usize..3,
        flips in proptest::collection::vec((any::<prop::sample::Index>(), prop_oneof![prop::sample::select(b"0123456789 \n-".to_vec()), any::<u8>()]), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        let format = [CloudFormat::PlyAscii, CloudFormat::PlyBinaryLittleEndian, CloudFormat::PlyBinaryBigEndian][which];
        let mut bytes = ply(format, &points());
        for (at, v) in flips {
            let k = at.index(bytes.len());
            bytes[k] = v;
        }
        bytes.truncate(cut.index(bytes.len() + 1).max(bytes.len() / 2));
        if let Ok(c) = read_ply_bytes(&bytes) {
            prop_assert!(c.points.len() + c.non_finite <= bytes.len());
        }
    }
}
