//! URDF loading: malformed files give errors naming the element, defective-but-usable ones load
//! with warnings naming the link, and fixed joints are merged with their inertias combined.

use cairn_robots::urdf::{FindingKind, UrdfLoadError};
use cairn_robots::InertiaCheckError;
use cairn_robots::{load_urdf_file, load_urdf_str};
use crate::common::*;

fn fixture(name: &str) -> std::path::PathBuf {
    robots_dir().join("fixtures").join(name)
}

#[test]
fn a_cycle_of_joints_is_an_error_listing_the_links_on_it() {
    let err = load_urdf_file(fixture("cycle.urdf")).unwrap_err();
    match &err {
        UrdfLoadError::Cycle { links } => {
            let mut sorted = links.clone();
            sorted.sort();
            assert_eq!(sorted, ["leg_a", "leg_b", "leg_c"]);
        }
        other => panic!("expected a cycle error, got {other:?}"),
    }
    assert!(err.to_string().contains("leg_a"), "{err}");
}

#[test]
fn a_missing_link_is_an_error_naming_the_joint_and_the_link() {
    let err = load_urdf_file(fixture("missing_link.urdf")).unwrap_err();
    assert_eq!(err.to_string(), "joint `knee` names child link `shank`, which does not exist");
}

#[test]
fn a_nan_mass_is_an_error_naming_the_link() {
    let err = load_urdf_file(fixture("nan_mass.urdf")).unwrap_err();
    assert!(matches!(&err, UrdfLoadError::NonFinite { element, field, .. } if element == "link `thigh`" && field == "mass"), "{err:?}");
    assert_eq!(err.to_string(), "link `thigh` has a non-finite mass: NaN");
}

#[test]
fn a_clearly_negative_moment_on_a_heavy_link_is_an_error_naming_the_link() {
    let err = load_urdf_file(fixture("heavy_non_pd.urdf")).unwrap_err();
    match &err {
        UrdfLoadError::Inertia(InertiaCheckError::NegativeMoment { link, mass, moments }) => {
            assert_eq!(link, "thigh");
            assert_eq!(*mass, 2.0);
            assert!((moments[0] + 0.01).abs() < 1e-12 && (moments[2] - 0.05).abs() < 1e-12, "{moments:?}");
        }
        other => panic!("expected an inertia error, got {other:?}"),
    }
    assert!(err.to_string().starts_with("link `thigh` (2 kg) has a negative principal moment of inertia"), "{err}");
}

#[test]
fn a_dummy_base_link_with_1e_6_entries_loads_as_written_with_a_warning() {
    // Every entry 1e-6: principal moments 0, 0, 3e-6, a rod-like rank-one inertia that Pinocchio
    // also takes as written. Merged into the 5 kg trunk, the base body is sound.
    let loaded = load_urdf_file(fixture("dummy_base.urdf")).expect("loads");
    assert_eq!(loaded.findings.len(), 1, "{:?}", loaded.findings);
    let f = &loaded.findings[0];
    assert_eq!(f.kind, FindingKind::ZeroMoment);
    assert_eq!(f.element, "link `base_link`");
    assert!(f.to_string().contains("2 of its principal moments"), "{f}");
    assert_eq!(loaded.model.total_mass(), 6.000001);
}

#[test]
fn a_triangle_inequality_violation_is_judged_on_the_merged_body() {
    // camera_link alone breaks it; merged into the 5 kg base the body is physical: no warning.
    let loaded = load_urdf_file(fixture("triangle.urdf")).expect("loads");
    assert!(loaded.findings.is_empty(), "{:?}", loaded.findings);
    assert!((loaded.model.total_mass() - 6.2).abs() < 1e-12);
    // On a movable joint the camera is a body of its own: the warning names it.
    let moving = std::fs::read_to_string(fixture("triangle.urdf")).unwrap().replace(r#"name="camera_joint" type="fixed""#, r#"name="camera_joint" type="continuous""#);
    let loaded = load_urdf_str(&moving).expect("loads");
    assert_eq!(loaded.findings.len(), 1, "{:?}", loaded.findings);
    assert_eq!(loaded.findings[0].kind, FindingKind::TriangleInequality);
    assert_eq!(loaded.findings[0].element, "body `camera_link`");
}

#[test]
fn a_light_link_with_a_positive_definite_inertia_keeps_its_mass_without_a_warning() {
    // A1's imu_link is exactly 1 g with a valid inertia: kept as written.
    let loaded = load_urdf_file(fixture("a1.urdf")).expect("loads");
    assert!(loaded.findings.is_empty(), "{:?}", loaded.findings);
    let trunk = &loaded.model.bodies[0];
    assert!(trunk.merged_links.contains(&"imu_link".to_string()), "{:?}", trunk.merged_links);
}

fn two_link(joint_extra: &str, child_inertial: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="child">{child_inertial}</link>
  <joint name="j" {joint_extra}><parent link="base"/><child link="child"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#
    )
}

const UNIT_INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

#[test]
fn negative_mass_is_an_error_naming_the_link() {
    let urdf = two_link(
        r#"type="revolute""#,
        r#"<inertial><mass value="-1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#,
    );
    let err = load_urdf_str(&urdf).unwrap_err();
    assert_eq!(err.to_string(), "link `child` has negative mass -1 kg");
}

#[test]
fn a_non_finite_joint_origin_is_an_error_naming_the_joint() {
    let urdf = two_link(r#"type="revolute"><origin xyz="0 inf 0"/"#, UNIT_INERTIAL);
    let err = load_urdf_str(&urdf).unwrap_err();
    assert!(err.to_string().starts_with("joint `j` has a non-finite origin xyz"), "{err}");
}

#[test]
fn inverted_limits_are_an_error_naming_the_joint() {
    let urdf = two_link(r#"type="revolute""#, UNIT_INERTIAL).replace(r#"lower="-1" upper="1""#, r#"lower="1" upper="-1""#);
    let err = load_urdf_str(&urdf).unwrap_err();
    assert_eq!(err.to_string(), "joint `j` has invalid limits: lower 1 exceeds upper -1");
}

#[test]
fn two_root_links_are_an_error_listing_both() {
    let urdf = r#"<robot name="t"><link name="a"/><link name="b"/></robot>"#;
    let err = load_urdf_str(urdf).unwrap_err();
    assert_eq!(err.to_string(), r#"the URDF has several root links (links without a parent joint): ["a", "b"]"#);
}

#[test]
fn a_floating_joint_below_the_root_is_reported_as_unsupported() {
    let urdf = two_link(r#"type="floating""#, UNIT_INERTIAL);
    let err = load_urdf_str(&urdf).unwrap_err();
    assert!(err.to_string().starts_with("joint `j` has type `floating`"), "{err}");
}

#[test]
fn a_fixed_child_is_merged_with_its_inertia_moved_by_the_parallel_axis_theorem() {
    // A 1 kg point-like cube 0.5 m along x on a fixed joint adds m d^2 = 0.25 to Iyy and Izz
    // about the base origin; the combined centre of mass moves to x = 0.5 / 3.
    let urdf = two_link(r#"type="fixed"><origin xyz="0.5 0 0"/"#, UNIT_INERTIAL);
    let loaded = load_urdf_str(&urdf).unwrap();
    let m = &loaded.model;
    assert_eq!(m.nbodies(), 1);
    let y = m.bodies[0].inertia;
    assert_eq!(y.mass, 3.0);
    assert!((y.com.x - 0.5 / 3.0).abs() < 1e-15);
    let about_origin = y.rotational_com[(1, 1)] + y.mass * y.com.x * y.com.x;
    assert!((about_origin - (0.1 + 0.01 + 0.25)).abs() < 1e-14, "{about_origin}");
    // The merged link and its joint stay reachable as frames at the right place.
    let f = m.frame_id("child").unwrap();
    assert_eq!(m.frames[f].body_X_frame.translation.x, 0.5);
    assert!(m.frame_id("j").is_some());
}

#[test]
fn llama_loads_with_twelve_joints_limits_and_no_findings() {
    let loaded = load_urdf_file(robots_dir().join("llama/llama.urdf")).unwrap();
    assert!(loaded.findings.is_empty(), "{:?}", loaded.findings);
    let m = &loaded.model;
    assert_eq!(m.joint_names().len(), 12);
    let knee = &m.bodies[m.body_of_joint("fl_knee").unwrap()];
    let lim = knee.limits.unwrap();
    assert_eq!((lim.lower, lim.upper), (-2.09, 0.0));
    let roll = &m.bodies[m.body_of_joint("fl_hip_roll").unwrap()];
    assert_eq!(roll.parent_X_joint.translation, nalgebra::Vector3::new(0.52, 0.175, 0.0));
    // The shank body carries the merged point foot.
    let shank = &m.bodies[m.body_of_joint("fl_knee").unwrap()];
    assert_eq!(shank.merged_links, ["fl_foot"]);
    assert!((shank.inertia.mass - 1.6).abs() < 1e-12);
}
