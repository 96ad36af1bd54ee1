//! Inertias as people publish them: point masses, rods, round-off and zero-inertia sensor links
//! load with a warning naming the link; what would make the dynamics wrong (a clearly negative
//! moment, NaN, a joint whose body has no inertia about its axis, no mass at all) is refused
//! naming the link.

use cairn_robots::urdf::{FindingKind, LoadedUrdf, UrdfLoadError};
use cairn_robots::{load_urdf_str, InertiaCheckError};

/// A 5 kg trunk with one 1 kg thigh on a hip about y, and `extra` (links and joints) added.
fn robot(extra: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="trunk"><inertial><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial></link>
  <link name="thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial></link>
  <joint name="hip" type="revolute"><parent link="trunk"/><child link="thigh"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="10"/></joint>
  {extra}
</robot>"#
    )
}

fn link(name: &str, mass: &str, ixx: &str, iyy: &str, izz: &str) -> String {
    format!(r#"<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>"#)
}

fn fixed(name: &str, parent: &str, child: &str, xyz: &str) -> String {
    format!(r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/><origin xyz="{xyz}"/></joint>"#)
}

fn revolute(name: &str, parent: &str, child: &str, xyz: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><origin xyz="{xyz}"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="10"/></joint>"#
    )
}

fn loads(extra: &str) -> LoadedUrdf {
    load_urdf_str(&robot(extra)).unwrap_or_else(|e| panic!("refused: {e}"))
}

fn the_one_finding(loaded: &LoadedUrdf) -> (FindingKind, String, String) {
    assert_eq!(loaded.findings.len(), 1, "{:?}", loaded.findings);
    let f = &loaded.findings[0];
    (f.kind, f.element.clone(), f.to_string())
}

#[test]
fn a_zero_inertia_point_mass_on_a_fixed_joint_loads_with_a_warning_naming_it() {
    let extra = link("FL_contact", "0.01", "0", "0", "0") + &fixed("contact_joint", "thigh", "FL_contact", "0 0 -0.2");
    let loaded = loads(&extra);
    let (kind, element, text) = the_one_finding(&loaded);
    assert_eq!((kind, element.as_str()), (FindingKind::PointMass, "link `FL_contact`"));
    assert!(text.contains("a point mass of 0.01 kg"), "{text}");
    // Merged into the thigh: 10 g more, 0.2 m down the leg.
    let thigh = &loaded.model.bodies[1];
    assert_eq!(thigh.merged_links, ["FL_contact"]);
    assert!((thigh.inertia.mass - 1.01).abs() < 1e-15);
}

#[test]
fn an_18_g_sensor_link_with_zero_inertia_loads_with_a_warning_naming_it() {
    let extra = link("trunk_imu", "0.018", "0", "0", "0") + &fixed("imu_joint", "trunk", "trunk_imu", "0.05 0 0.02");
    let loaded = loads(&extra);
    let (kind, element, _) = the_one_finding(&loaded);
    assert_eq!((kind, element.as_str()), (FindingKind::PointMass, "link `trunk_imu`"));
    assert!((loaded.model.total_mass() - 6.018).abs() < 1e-12);
}

#[test]
fn a_rod_with_one_zero_moment_loads_with_a_warning_even_on_a_movable_joint() {
    // A 50 g antenna along x swinging about y: it has inertia about its joint's axis.
    let extra = link("antenna", "0.05", "0", "1e-4", "1e-4") + &revolute("antenna_joint", "trunk", "antenna", "0 0 0.1");
    let loaded = loads(&extra);
    let (kind, element, text) = the_one_finding(&loaded);
    assert_eq!((kind, element.as_str()), (FindingKind::ZeroMoment, "link `antenna`"));
    assert!(text.contains("1 of its principal moments"), "{text}");
}

#[test]
fn a_minus_1e_19_moment_is_round_off_and_loads_with_a_warning_naming_the_link() {
    // As ANYmal C's hatch: 0.001 in every entry gives principal moments of about -1e-19, 0, 0.003.
    let extra = link("hatch", "0.142", "-1e-19", "0.003", "0.003") + &fixed("base_hatch", "trunk", "hatch", "0 0 0");
    let loaded = loads(&extra);
    let (kind, element, text) = the_one_finding(&loaded);
    assert_eq!((kind, element.as_str()), (FindingKind::ZeroMoment, "link `hatch`"));
    assert!(text.contains("round-off"), "{text}");
    // Loaded as written, as Pinocchio does.
    assert_eq!(loaded.model.bodies[0].merged_links, ["hatch"]);
}

#[test]
fn a_point_mass_body_away_from_its_axis_loads_and_one_on_its_axis_is_refused() {
    // A 0.3 kg point mass 0.2 m from a knee axis has m d^2 = 0.012 kg m^2 about it.
    let away = link("calf", "0.3", "0", "0", "0") + &revolute("knee", "thigh", "calf", "0 0 -0.2");
    let away = away.replace(r#"<inertial><mass"#, r#"<inertial><origin xyz="0 0 -0.2"/><mass"#);
    let (kind, element, _) = the_one_finding(&loads(&away));
    assert_eq!((kind, element.as_str()), (FindingKind::PointMass, "link `calf`"));
    let on_axis = link("calf", "0.3", "0", "0", "0") + &revolute("knee", "thigh", "calf", "0 0 -0.2");
    let err = load_urdf_str(&robot(&on_axis)).unwrap_err();
    assert!(matches!(&err, UrdfLoadError::Inertia(InertiaCheckError::JointWithoutInertia { joint, link, .. }) if joint == "knee" && link == "calf"), "{err:?}");
}

#[test]
fn a_moving_body_made_sound_by_its_merged_links_loads_with_a_body_warning() {
    // A massless knee body carrying a point-mass foot 0.2 m down: singular as a body, but the
    // knee has the foot's m d^2 about its axis.
    let extra = r#"<link name="calf"/>"#.to_string()
        + &revolute("knee", "thigh", "calf", "0 0 -0.2")
        + &link("foot", "0.1", "0", "0", "0")
        + &fixed("foot_joint", "calf", "foot", "0 0 -0.2");
    let loaded = loads(&extra);
    let kinds: Vec<_> = loaded.findings.iter().map(|f| (f.kind, f.element.as_str())).collect();
    assert_eq!(kinds, [(FindingKind::PointMass, "link `foot`"), (FindingKind::BodyInertiaSingular, "body `calf`")]);
}

#[test]
fn a_minus_0_01_moment_is_refused_naming_the_link() {
    let extra = link("shell", "0.5", "-0.01", "0.02", "0.02") + &fixed("shell_joint", "trunk", "shell", "0 0 0.1");
    let err = load_urdf_str(&robot(&extra)).unwrap_err();
    assert!(matches!(&err, UrdfLoadError::Inertia(InertiaCheckError::NegativeMoment { link, .. }) if link == "shell"), "{err:?}");
    assert!(err.to_string().starts_with("link `shell` (0.5 kg) has a negative principal moment of inertia"), "{err}");
}

#[test]
fn a_nan_moment_is_refused_naming_the_link_and_the_entry() {
    let extra = link("shell", "0.5", "NaN", "0.02", "0.02") + &fixed("shell_joint", "trunk", "shell", "0 0 0.1");
    let err = load_urdf_str(&robot(&extra)).unwrap_err();
    assert!(matches!(&err, UrdfLoadError::NonFinite { element, field, .. } if element == "link `shell`" && field == "inertia.ixx"), "{err:?}");
}

#[test]
fn a_massless_moving_leaf_with_no_merged_children_is_refused_naming_the_link_and_joint() {
    let extra = r#"<link name="sensor_arm"/>"#.to_string() + &revolute("arm_joint", "thigh", "sensor_arm", "0 0 -0.1");
    let err = load_urdf_str(&robot(&extra)).unwrap_err();
    assert!(
        matches!(&err, UrdfLoadError::Inertia(InertiaCheckError::JointWithoutInertia { joint, link, inertia }) if joint == "arm_joint" && link == "sensor_arm" && *inertia == 0.0),
        "{err:?}"
    );
    assert!(err.to_string().starts_with("joint `arm_joint` moves link `sensor_arm`, which with everything it carries has no inertia"), "{err}");
}

#[test]
fn a_robot_without_mass_is_refused() {
    let urdf = r#"<robot name="ghost"><link name="a"/><link name="b"/>
      <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#;
    let err = load_urdf_str(urdf).unwrap_err();
    assert!(matches!(err, UrdfLoadError::Inertia(InertiaCheckError::ZeroTotalMass)), "{err:?}");
}
