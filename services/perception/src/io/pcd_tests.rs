//! Tests of the PCD reader and writer on files made here, field by field.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

/// One declared field of a test file.
#[derive(Clone, Copy)]
struct F {
    name: &'static str,
    ty: &'static str,
    size: usize,
    count: usize,
}

const fn f(name: &'static str, ty: &'static str, size: usize, count: usize) -> F {
    F { name, ty, size, count }
}

/// A mixed layout: coordinates of three types out of order among skipped fields.
const MIXED: [F; 6] = [f("rgb", "U", 4, 1), f("z", "F", 8, 1), f("normal", "F", 4, 3), f("x", "I", 2, 1), f("y", "F", 4, 1), f("intensity", "U", 1, 1)];

/// Values of a point of MIXED in token order, and its x, y, z as the reader gives them.
fn mixed_rows() -> (Vec<Vec<f64>>, Vec<[f32; 3]>, usize) {
    let xyz: [[f64; 3]; 5] = [[1.0, 0.5, 0.1], [-3.0, 1.25, 2.718_281_7], [7.0, f64::NAN, 0.0], [-32768.0, -0.0, 1e-3], [12.0, 3.5, -4.75]];
    let rows = xyz.iter().enumerate().map(|(i, p)| vec![4_808_000.0 + i as f64, p[2], 0.0, 0.6, -0.8, p[0], p[1], 200.0]).collect();
    let finite: Vec<[f32; 3]> = xyz.iter().filter(|p| p.iter().all(|v| v.is_finite())).map(|p| [p[0] as f32, p[1] as f32, p[2] as f32]).collect();
    (rows, finite, 1)
}

fn header(fields: &[F], width: usize, height: usize, points: usize, data: &str) -> String {
    let join = |g: &dyn Fn(&F) -> String| fields.iter().map(g).collect::<Vec<_>>().join(" ");
    format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\nWIDTH {width}\nHEIGHT {height}\nVIEWPOINT 1 2 3 0 1 0 0\nPOINTS {points}\nDATA {data}\n",
        join(&|f| f.name.to_string()),
        join(&|f| f.size.to_string()),
        join(&|f| f.ty.to_string()),
        join(&|f| f.count.to_string()),
    )
}

/// One value as stored little-endian.
fn encode(ty: &str, size: usize, v: f64) -> Vec<u8> {
    match (ty, size) {
        ("F", 4) => (v as f32).to_le_bytes().to_vec(),
        ("F", 8) => v.to_le_bytes().to_vec(),
        ("U", 1) => vec![v as u8],
        ("U", 4) => (v as u32).to_le_bytes().to_vec(),
        ("I", 2) => (v as i16).to_le_bytes().to_vec(),
        _ => panic!("no encoding for {ty}{size} in the tests"),
    }
}

/// A field's values of every row: the columns it owns.
fn columns(fields: &[F]) -> Vec<std::ops::Range<usize>> {
    let mut at = 0;
    fields.iter().map(|f| { at += f.count; at - f.count..at }).collect()
}

fn ascii(fields: &[F], rows: &[Vec<f64>]) -> Vec<u8> {
    let mut s = header(fields, rows.len(), 1, rows.len(), "ascii");
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| if v.is_nan() { "nan".to_string() } else { v.to_string() }).collect();
        s += &(line.join(" ") + "\n");
    }
    s.into_bytes()
}

fn binary(fields: &[F], rows: &[Vec<f64>]) -> Vec<u8> {
    let mut out = header(fields, rows.len(), 1, rows.len(), "binary").into_bytes();
    for r in rows {
        for (f, cols) in fields.iter().zip(columns(fields)) {
            r[cols].iter().for_each(|&v| out.extend(encode(f.ty, f.size, v)));
        }
    }
    out
}

/// The uncompressed body of `binary_compressed`: field by field.
fn by_field(fields: &[F], rows: &[Vec<f64>]) -> Vec<u8> {
    let mut data = Vec::new();
    for (f, cols) in fields.iter().zip(columns(fields)) {
        for r in rows {
            r[cols.clone()].iter().for_each(|&v| data.extend(encode(f.ty, f.size, v)));
        }
    }
    data
}

fn compressed(fields: &[F], rows: &[Vec<f64>]) -> Vec<u8> {
    let data = by_field(fields, rows);
    let stream = lzf::compress(&data);
    let mut out = header(fields, rows.len(), 1, rows.len(), "binary_compressed").into_bytes();
    out.extend((stream.len() as u32).to_le_bytes());
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(stream);
    out
}

#[test]
fn ascii_binary_and_compressed_of_mixed_fields_read_the_same_points() {
    let (rows, want, nan) = mixed_rows();
    for (bytes, format) in [(ascii(&MIXED, &rows), CloudFormat::PcdAscii), (binary(&MIXED, &rows), CloudFormat::PcdBinary), (compressed(&MIXED, &rows), CloudFormat::PcdBinaryCompressed)] {
        let c = read_pcd_bytes(&bytes).unwrap();
        assert_eq!(c.format, format);
        assert_eq!(c.points.len(), want.len(), "{format:?}");
        for (got, w) in c.points.iter().zip(&want) {
            assert_eq!(got.map(f32::to_bits), w.map(f32::to_bits), "{format:?}");
        }
        assert_eq!(c.non_finite, nan, "{format:?}");
        assert_eq!(c.viewpoint, Some(Pose { position_m: [1.0, 2.0, 3.0], orientation_xyzw: [1.0, 0.0, 0.0, 0.0] }), "{format:?}");
    }
}

/// Points spread over magnitudes and signs, with a NaN and the edge values of f32.
fn random_points(n: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts: Vec<[f32; 3]> = (0..n).map(|_| [0; 3].map(|_: u8| rng.random_range(-50.0f32..50.0) * 10f32.powi(rng.random_range(-6..3)))).collect();
    pts.extend([[f32::MIN_POSITIVE / 8.0, -0.0, f32::MAX], [f32::NAN, 1.0, 2.0]]);
    pts
}

#[test]
fn written_binary_and_its_ascii_twin_read_equal_bit_for_bit() {
    let pts = random_points(200, 1);
    let vp = Pose { position_m: [0.1, -2.0, 1e-9], orientation_xyzw: [0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2, std::f64::consts::FRAC_1_SQRT_2] };
    let bin = read_pcd_bytes(&write_pcd_bytes(&pts, Some(&vp)).unwrap()).unwrap();
    let mut text = header(&[f("x", "F", 4, 1), f("y", "F", 4, 1), f("z", "F", 4, 1)], pts.len(), 1, pts.len(), "ascii");
    for p in &pts {
        // `{}` of an f32 is the shortest text that parses back to it.
        text += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    let asc = read_pcd_bytes(text.as_bytes()).unwrap();
    let bits = |c: &LoadedCloud| c.points.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    let finite: Vec<[u32; 3]> = pts.iter().filter(|p| p.iter().all(|v| v.is_finite())).map(|p| p.map(f32::to_bits)).collect();
    assert_eq!(bits(&bin), finite);
    assert_eq!(bits(&asc), finite);
    assert_eq!((bin.non_finite, asc.non_finite), (1, 1));
    assert_eq!(bin.viewpoint, Some(vp));
    assert_eq!(bin.format, CloudFormat::PcdBinary);
}

#[test]
fn no_viewpoint_writes_the_identity() {
    let c = read_pcd_bytes(&write_pcd_bytes(&[[1.0, 2.0, 3.0]], None).unwrap()).unwrap();
    assert_eq!((c.viewpoint, c.points), (Some(Pose::IDENTITY), vec![[1.0, 2.0, 3.0]]));
    let empty = read_pcd_bytes(&write_pcd_bytes(&[], None).unwrap()).unwrap();
    assert!(empty.points.is_empty() && empty.non_finite == 0);
}

#[test]
fn a_bad_viewpoint_is_not_written() {
    let nan = Pose { position_m: [f64::NAN, 0.0, 0.0], ..Pose::IDENTITY };
    let long = Pose { orientation_xyzw: [0.0, 0.0, 0.0, 2.0], ..Pose::IDENTITY };
    for v in [nan, long] {
        assert!(matches!(write_pcd_bytes(&[], Some(&v)), Err(CloudWriteError::Viewpoint { .. })), "{v:?}");
    }
}

#[test]
fn older_headers_default_size_type_count_height_and_viewpoint() {
    let v5 = read_pcd_bytes(b"VERSION .5\nCOLUMNS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n").unwrap();
    assert_eq!((v5.points, v5.viewpoint), (vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], None));
    let bare = read_pcd_bytes(b"FIELDS z y x\nPOINTS 1\nDATA ascii\n3 2 1").unwrap();
    assert_eq!(bare.points, vec![[1.0, 2.0, 3.0]]);
    let organised = read_pcd_bytes(b"FIELDS x y z\nWIDTH 2\nHEIGHT 2\nDATA ascii\n0 0 0\n1 0 0\n0 1 0\nnan nan nan\n").unwrap();
    assert_eq!((organised.points.len(), organised.non_finite), (3, 1));
}

#[test]
fn viewpoints_are_normalised_or_refused() {
    let read = |vp: &str| read_pcd_bytes(format!("FIELDS x y z\nVIEWPOINT {vp}\nPOINTS 0\nDATA ascii\n").as_bytes());
    let q = read("0 0 0 0.7071 0 0 0.7071").unwrap().viewpoint.unwrap().orientation_xyzw;
    assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12 && (q[2] - q[3]).abs() < 1e-15, "{q:?}");
    for bad in ["0 0 0 0 0 0 0", "0 0 0 1 0 0", "nan 0 0 1 0 0 0", "0 0 0 1 0 0 zero"] {
        assert!(matches!(read(bad), Err(CloudReadError::Header { line: 2, .. })), "{bad}: {:?}", read(bad));
    }
}

#[test]
fn a_header_cut_before_its_data_line_is_a_header_error() {
    let full = header(&[f("x", "F", 4, 1), f("y", "F", 4, 1), f("z", "F", 4, 1)], 1, 1, 1, "binary");
    let data_at = full.find("DATA").unwrap();
    let mut cuts: Vec<usize> = full.match_indices('\n').map(|(i, _)| i + 1).filter(|&i| i <= data_at).collect();
    cuts.extend([0, 20, data_at - 3, data_at + 2]);
    for cut in cuts {
        let e = read_pcd_bytes(&full.as_bytes()[..cut]).unwrap_err();
        assert!(matches!(e, CloudReadError::Header { .. }), "cut at {cut}: {e:?}");
    }
    let e = read_pcd_bytes(&full.as_bytes()[..data_at]).unwrap_err().to_string();
    assert!(e.starts_with("<bytes>: header line 10: the header ends before its DATA line"), "{e}");
}

#[test]
fn an_unknown_data_kind_is_named_with_its_line() {
    let text = header(&[f("x", "F", 4, 1), f("y", "F", 4, 1), f("z", "F", 4, 1)], 1, 1, 1, "binary_lz4");
    match read_pcd_bytes(text.as_bytes()) {
        Err(CloudReadError::UnknownDataKind { line, kind, .. }) => assert_eq!((line, kind.as_str()), (11, "binary_lz4")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_short_binary_body_is_truncated() {
    let good = write_pcd_bytes(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]], None).unwrap();
    match read_pcd_bytes(&good[..good.len() - 1]) {
        Err(CloudReadError::Truncated { expected_bytes, got, .. }) => assert_eq!((expected_bytes, got), (36, 35)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn points_must_agree_with_width_times_height() {
    let text = header(&[f("x", "F", 4, 1), f("y", "F", 4, 1), f("z", "F", 4, 1)], 3, 2, 5, "ascii");
    match read_pcd_bytes(text.as_bytes()) {
        Err(CloudReadError::CountMismatch { declared, found, .. }) => assert_eq!((declared, found), (5, 6)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn coordinate_fields_must_be_there_and_be_single_numbers() {
    let cases: [(&[F], &str); 5] = [
        (&[f("y", "F", 4, 1), f("z", "F", 4, 1)], "missing x"),
        (&[f("x", "F", 4, 2), f("y", "F", 4, 1), f("z", "F", 4, 1)], "x count"),
        (&[f("x", "F", 2, 1), f("y", "F", 4, 1), f("z", "F", 4, 1)], "x F2"),
        (&[f("x", "F", 4, 1), f("y", "F", 4, 1), f("z", "F", 4, 1), f("rgb", "Q", 4, 1)], "type Q"),
        (&[f("x", "F", 4, 1), f("x", "F", 4, 1), f("y", "F", 4, 1), f("z", "F", 4, 1)], "x twice"),
    ];
    for (fields, what) in cases {
        let e = read_pcd_bytes(header(fields, 0, 1, 0, "ascii").as_bytes()).unwrap_err();
        let ok = match what {
            "missing x" => matches!(e, CloudReadError::MissingField { field: "x", .. }),
            "x count" | "x twice" => matches!(&e, CloudReadError::UnsupportedField { field, .. } if field == "x"),
            "x F2" => matches!(&e, CloudReadError::UnsupportedType { field, ty, .. } if field == "x" && ty == "F 2"),
            _ => matches!(&e, CloudReadError::UnsupportedType { field, .. } if field == "rgb"),
        };
        assert!(ok, "{what}: {e:?}");
    }
}

#[test]
fn header_lines_must_be_consistent() {
    for (text, line) in [
        ("FIELDS x y z\nSIZE 4 4\nPOINTS 0\nDATA ascii\n", 2),
        ("FIELDS x y z\nPOINTS 0\nPOINTS 0\nDATA ascii\n", 3),
        ("FIELDS x y z\nCOUNT 1 0 1\nPOINTS 0\nDATA ascii\n", 2),
        ("FIELDS x y z\nWIDTH two\nDATA ascii\n", 2),
        ("FIELDS x y z\nDATA ascii\n", 2),
        ("FIELDS x y z\nPOINTS 1\nCOLOUR red\nDATA ascii\n", 3),
        ("POINTS 1\nDATA ascii\n", 2),
    ] {
        match read_pcd_bytes(text.as_bytes()) {
            Err(CloudReadError::Header { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn ascii_bodies_must_hold_exactly_the_declared_points() {
    let head = "FIELDS x y z\nPOINTS 2\nDATA ascii\n";
    let count = |body: &str| match read_pcd_bytes(format!("{head}{body}").as_bytes()) {
        Err(CloudReadError::CountMismatch { declared, found, .. }) => (declared, found),
        other => panic!("{body:?}: {other:?}"),
    };
    assert_eq!(count("1 2 3\n"), (2, 1));
    assert_eq!(count("1 2 3\n4 5 6\n7 8 9\n"), (2, 3));
    for (body, line) in [("1 2 3\n4 5\n", 5), ("1 2 3 4\n", 4), ("1 2 3\n\n4 five 6\n", 6)] {
        assert!(matches!(read_pcd_bytes(format!("{head}{body}").as_bytes()), Err(CloudReadError::Parse { line: l, .. }) if l == line), "{body:?}");
    }
}

#[test]
fn compressed_bodies_check_both_sizes_and_the_stream() {
    let (rows, _, _) = mixed_rows();
    let good = compressed(&MIXED, &rows);
    let body_at = good.windows(18).position(|w| w == b"binary_compressed\n").unwrap() + 18;
    let stream_len = u32::from_le_bytes(good[body_at..body_at + 4].try_into().unwrap()) as usize;
    assert_eq!(good.len(), body_at + 8 + stream_len);
    assert!(matches!(read_pcd_bytes(&good[..body_at + 5]), Err(CloudReadError::Truncated { expected_bytes: 8, got: 5, .. })));
    assert!(matches!(read_pcd_bytes(&good[..good.len() - 1]), Err(CloudReadError::Truncated { .. })));
    let mut wrong_size = good.clone();
    wrong_size[body_at + 4] ^= 1;
    assert!(matches!(read_pcd_bytes(&wrong_size), Err(CloudReadError::CountMismatch { .. })));
    // A stream that stops early, declared as shorter: the data runs out, never read past.
    let mut short = good[..good.len() - 2].to_vec();
    short[body_at..body_at + 4].copy_from_slice(&((stream_len - 2) as u32).to_le_bytes());
    let e = read_pcd_bytes(&short).unwrap_err();
    assert!(matches!(e, CloudReadError::Decompress { .. }), "{e:?}");
    assert!(e.to_string().contains("corrupt LZF data"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]

    /// Flipped and cut bytes anywhere (header, sizes, stream): an error or a cloud, no panic.
    #[test]
    fn corrupting_a_compressed_file_never_panics(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8),
        cut in any::<prop::sample::Index>(),
        in_body in any::<bool>(),
    ) {
        let (rows, _, _) = mixed_rows();
        let rows: Vec<Vec<f64>> = rows.iter().cycle().take(60).cloned().collect();
        let mut bytes = compressed(&MIXED, &rows);
        let body_at = if in_body { bytes.len() - 40 } else { 0 };
        for (at, v) in flips {
            let k = body_at + at.index(bytes.len() - body_at);
            bytes[k] = v;
        }
        bytes.truncate(cut.index(bytes.len() + 1).max(body_at));
        if let Ok(c) = read_pcd_bytes(&bytes) {
            prop_assert!(c.points.len() + c.non_finite <= 1 << 20);
        }
    }
}
