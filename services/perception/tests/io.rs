//! The cloud readers on real files (`tests/data/clouds`, see its README): two PCD
//! `binary_compressed` clouds from real sensors, and files written here from their points.
//!
//! Reference figures (first and last finite point, coordinate sums) come from an independent
//! decode of the same files: a plain Python LZF decoder and `struct`/`array` reads of the
//! field blocks (`tests/data/clouds/reference_decode.py`), sharing no code with the crate.

use std::path::{Path, PathBuf};

use cairn_perception::io::{read_cloud, write_pcd, CloudFormat, CloudReadError, LoadedCloud};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::Pose;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/clouds").join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cairn-perception-io");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn share(c: &LoadedCloud, lo: f32, hi: f32) -> f64 {
    c.points.iter().filter(|p| p[2] >= lo && p[2] <= hi).count() as f64 / c.points.len() as f64
}

fn sums(c: &LoadedCloud) -> [f64; 3] {
    c.points.iter().fold([0.0; 3], |s, p| [s[0] + f64::from(p[0]), s[1] + f64::from(p[1]), s[2] + f64::from(p[2])])
}

fn assert_near(got: [f64; 3], want: [f64; 3], what: &str) {
    for k in 0..3 {
        assert!((got[k] - want[k]).abs() < 1e-6 * want[k].abs().max(1.0), "{what}[{k}]: {} vs {}", got[k], want[k]);
    }
}

#[test]
fn anymal_stairs_reads_every_point_with_its_landings() {
    let c = read_cloud(&data("anymal_stairs_06.pcd")).unwrap();
    assert_eq!((c.points.len(), c.non_finite, c.format), (107_772, 0, CloudFormat::PcdBinaryCompressed));
    assert_eq!(c.viewpoint, Some(Pose::IDENTITY));
    assert_eq!(c.points[0], [5.23, 2.01, 1.24502]);
    assert_eq!(c.points[107_771], [1.29, -0.45, 0.711564]);
    assert_near(sums(&c), [360_969.720_865_011_2, 83_952.099_976_042_29, 108_642.653_427_600_86], "sums");
    // Odometry frame, z up: nothing below the landing or far above the top of the wall.
    let (zmin, zmax) = c.points.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[2]), b.max(p[2])));
    assert!(zmin > 0.35 && zmax < 2.0, "z {zmin}..{zmax}");
    // The landing (about 0.60 m) and the upper landing (about 1.27 m) are the two big planes;
    // the treads between them (0.77, 0.93, 1.11 m) are seen too.
    let (landing, top) = (share(&c, 0.55, 0.63), share(&c, 1.23, 1.31));
    assert!(landing > 0.15 && top > 0.35, "landing {landing:.3}, top {top:.3}");
    for tread in [0.77, 0.93, 1.11] {
        assert!(share(&c, tread - 0.03, tread + 0.03) > 0.02, "tread {tread}");
    }
}

#[test]
fn table_scene_keeps_its_finite_points_and_counts_the_nan() {
    let c = read_cloud(&data("table_scene_mug_stereo_textured.pcd")).unwrap();
    assert_eq!((c.points.len(), c.non_finite), (209_280, 97_920));
    assert_eq!(c.points.len() + c.non_finite, 640 * 480);
    // VIEWPOINT 0 0 0 0 1 0 0: half a turn about x (qw 0, qx 1).
    assert_eq!(c.viewpoint.unwrap().orientation_xyzw, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(c.points[0], [-0.38191, -0.4482, 2.0258]);
    assert_near(sums(&c), [19_930.185_864_931_802, -9_814.717_658_799_374, 264_682.154_889_404_8], "sums");
    // Camera frame: everything in front of the camera, the wall at about 2 m the farthest.
    assert!(c.points.iter().all(|p| p[2] > 0.5 && p[2] < 3.0));
    assert!(share(&c, 1.95, 2.25) > 0.2, "wall {}", share(&c, 1.95, 2.25));
}

#[test]
fn write_pcd_then_read_cloud_is_bit_for_bit() {
    let c = read_cloud(&data("anymal_stairs_06.pcd")).unwrap();
    let mut pts = c.points.clone();
    pts.extend([[f32::NAN, 0.0, 0.0], [-0.0, f32::MIN_POSITIVE / 4.0, f32::MAX]]);
    let vp = Pose { position_m: [0.3, -1.25, 0.601], orientation_xyzw: [0.1, -0.2, 0.3, (1.0f64 - 0.14).sqrt()] };
    let path = scratch("round_trip.pcd");
    write_pcd(&path, &pts, Some(&vp)).unwrap();
    let back = read_cloud(&path).unwrap();
    let bits = |v: &[[f32; 3]]| v.iter().filter(|p| p.iter().all(|x| x.is_finite())).map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(bits(&back.points), bits(&pts));
    assert_eq!((back.non_finite, back.viewpoint, back.format), (1, Some(vp), CloudFormat::PcdBinary));
}

#[test]
fn the_same_points_as_xyz_ply_and_pcd_read_equal_through_read_cloud() {
    let c = read_cloud(&data("anymal_stairs_06.pcd")).unwrap();
    let pts: Vec<[f32; 3]> = c.points.iter().step_by(97).copied().collect();
    let xyz: String = pts.iter().map(|p| format!("{}\t{},{} 0.5\n", p[0], p[1], p[2])).collect();
    std::fs::write(scratch("sub.xyz"), format!("# every 97th point of the stairs\n{xyz}")).unwrap();
    let mut ply = format!("ply\nformat binary_big_endian 1.0\nelement vertex {}\nproperty float z\nproperty float y\nproperty float x\nend_header\n", pts.len()).into_bytes();
    for p in &pts {
        [p[2], p[1], p[0]].iter().for_each(|v| ply.extend(v.to_be_bytes()));
    }
    std::fs::write(scratch("sub.PLY"), ply).unwrap();
    write_pcd(&scratch("sub.pcd"), &pts, None).unwrap();
    for (name, format) in [("sub.xyz", CloudFormat::Xyz), ("sub.PLY", CloudFormat::PlyBinaryBigEndian), ("sub.pcd", CloudFormat::PcdBinary)] {
        let got = read_cloud(&scratch(name)).unwrap();
        assert_eq!(got.format, format);
        assert_eq!(got.points, pts, "{name}");
    }
}

#[test]
fn a_damaged_real_file_is_an_error_naming_it_never_a_panic() {
    let good = std::fs::read(data("anymal_stairs_06.pcd")).unwrap();
    let body_at = good.windows(23).position(|w| w == b"DATA binary_compressed\n").unwrap() + 23;
    let stream_len = u32::from_le_bytes(good[body_at..body_at + 4].try_into().unwrap()) as usize;
    // PCL pads its compressed files: 3 901 zero bytes follow the stream, and are not read.
    let stream_end = body_at + 8 + stream_len;
    assert_eq!(good.len() - stream_end, 3_901);
    let path = scratch("damaged.pcd");
    // Cut in the sizes, in the stream, and one byte short of its end.
    for cut in [body_at + 3, body_at + 8 + 1000, stream_end / 2, stream_end - 1] {
        std::fs::write(&path, &good[..cut]).unwrap();
        match read_cloud(&path) {
            Err(e @ CloudReadError::Truncated { .. }) => assert!(e.to_string().contains("damaged.pcd"), "{e}"),
            Err(e) => panic!("cut at {cut}: {e}"),
            Ok(c) => panic!("cut at {cut}: read {} points", c.points.len()),
        }
    }
    // Random bytes of the stream overwritten: an error or a cloud of the declared size.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut errors, mut decompress) = (0, 0);
    for _ in 0..24 {
        let mut bad = good.clone();
        for _ in 0..rng.random_range(1..4) {
            let k = rng.random_range(body_at + 8..stream_end);
            bad[k] = rng.random();
        }
        match cairn_perception::io::read_pcd_bytes(&bad) {
            Ok(c) => assert_eq!(c.points.len() + c.non_finite, 107_772),
            Err(e) => {
                errors += 1;
                decompress += usize::from(matches!(e, CloudReadError::Decompress { .. }));
            }
        }
    }
    assert!(errors > 0 && decompress == errors, "{errors} errors, {decompress} of them Decompress");
}
