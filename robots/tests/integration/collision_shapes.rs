//! The URDF's collision shapes land on the bodies the simulator builds: a fixed-joint link's on
//! its parent body at the composed placement, a moving link's on its own body; a mesh is
//! skipped with a warning naming its link; a bad size is refused naming the link. The robot
//! TOML's `[collision]` is validated naming the key.

use cairn_robots::collision::{CollisionGeometry, CollisionReadError};
use cairn_robots::config::{RobotConfig, RobotConfigLoadError};
use cairn_robots::urdf::{FindingKind, UrdfLoadError};
use cairn_robots::load_urdf_str;
use crate::common::*;

/// A trunk with a bumper on a fixed joint, and a shank on a knee about y; `trunk`, `bumper`
/// and `shank` are the links' `<collision>` elements.
fn robot(trunk: &str, bumper: &str, shank: &str) -> String {
    let inertial = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    format!(
        r#"<robot name="t">
  <link name="trunk">{inertial}{trunk}</link>
  <link name="bumper">{bumper}</link>
  <joint name="bumper_joint" type="fixed"><parent link="trunk"/><child link="bumper"/><origin xyz="0.4 0 0" rpy="0 0 1.5707963267948966"/></joint>
  <link name="shank">{inertial}{shank}</link>
  <joint name="knee" type="revolute"><parent link="trunk"/><child link="shank"/><origin xyz="0 0.2 -0.1"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="10"/></joint>
</robot>"#
    )
}

fn collision(xyz: &str, geometry: &str) -> String {
    format!(r#"<collision><origin xyz="{xyz}"/><geometry>{geometry}</geometry></collision>"#)
}

#[test]
fn a_fixed_links_shape_lands_on_its_parent_body_and_a_moving_links_on_its_own() {
    let text = robot(
        &collision("0 0 0.05", r#"<box size="0.5 0.2 0.1"/>"#),
        &collision("0.1 0 0", r#"<cylinder radius="0.05" length="0.2"/>"#),
        &collision("0 0 -0.3", r#"<sphere radius="0.02"/>"#),
    );
    let loaded = load_urdf_str(&text).unwrap();
    assert!(loaded.findings.is_empty(), "{:?}", loaded.findings);
    let c = &loaded.collisions;
    assert_eq!(c.len(), 3);
    assert_eq!((c[0].link.as_str(), c[0].body, c[0].geometry), ("trunk", 0, CollisionGeometry::Box { size_m: [0.5, 0.2, 0.1] }));
    assert!((c[0].body_X_shape.translation - nalgebra::Vector3::new(0.0, 0.0, 0.05)).norm() < 1e-15);
    // The bumper is merged into the trunk: its shape sits 0.1 m along the bumper's x, which the
    // joint turns onto the trunk's y.
    assert_eq!((c[1].link.as_str(), c[1].body), ("bumper", 0));
    assert!((c[1].body_X_shape.translation - nalgebra::Vector3::new(0.4, 0.1, 0.0)).norm() < 1e-12, "{}", c[1].body_X_shape.translation);
    assert_eq!(c[1].geometry, CollisionGeometry::Cylinder { radius_m: 0.05, length_m: 0.2 });
    let shank = loaded.model.body_of_joint("knee").unwrap();
    assert_eq!((c[2].link.as_str(), c[2].body, c[2].geometry), ("shank", shank, CollisionGeometry::Sphere { radius_m: 0.02 }));
}

#[test]
fn a_mesh_is_skipped_with_a_warning_naming_its_link() {
    let text = robot("", &collision("0 0 0", r#"<mesh filename="package://t/bumper.stl"/>"#), &collision("0 0 -0.3", r#"<sphere radius="0.02"/>"#));
    let loaded = load_urdf_str(&text).unwrap();
    assert_eq!(loaded.collisions.len(), 1, "only the sphere: {:?}", loaded.collisions);
    assert_eq!(loaded.findings.len(), 1, "{:?}", loaded.findings);
    let f = &loaded.findings[0];
    assert_eq!((f.kind, f.element.as_str()), (FindingKind::MeshCollisionIgnored, "link `bumper`"));
    assert!(f.to_string().contains("mesh"), "{f}");
}

#[test]
fn a_negative_radius_or_a_nan_size_is_refused_naming_the_link() {
    let err = load_urdf_str(&robot("", "", &collision("0 0 -0.3", r#"<sphere radius="-0.02"/>"#))).unwrap_err();
    assert!(matches!(&err, UrdfLoadError::Collision(CollisionReadError::NonPositive { link, field: "radius", .. }) if link == "shank"), "{err}");
    assert_eq!(err.to_string(), "link `shank` collision 0: radius must be positive, got -0.02 m");
    let err = load_urdf_str(&robot(&collision("0 0 0", r#"<box size="0.5 NaN 0.1"/>"#), "", "")).unwrap_err();
    assert!(matches!(&err, UrdfLoadError::Collision(CollisionReadError::NonFinite { link, field: "box size", .. }) if link == "trunk"), "{err}");
}

fn llama_toml_with(section: &str) -> Result<RobotConfig, RobotConfigLoadError> {
    // LLAMA's own `[collision]` (its foot radius) is replaced by the test's.
    let shipped = std::fs::read_to_string(robots_dir().join("llama/llama.toml")).unwrap();
    let mut table: toml::Table = shipped.parse().unwrap();
    table.remove("collision");
    let text = toml::to_string(&table).unwrap() + section;
    let cfg = RobotConfig::from_toml_str(&text, "test.toml")?;
    cfg.validate(&llama())?;
    Ok(cfg)
}

#[test]
fn a_collision_section_parses_and_its_bad_values_are_refused_naming_the_key() {
    let cfg = llama_toml_with("\n[collision]\nbody_size_m = [0.6, 0.3, 0.2]\nbody_center_m = [0.0, 0.0, 0.05]\nfoot_radius_m = 0.02\n").unwrap();
    assert_eq!((cfg.collision.body_size_m, cfg.collision.body_center_m, cfg.collision.foot_radius_m), (Some([0.6, 0.3, 0.2]), [0.0, 0.0, 0.05], Some(0.02)));
    let key = |section: &str| match llama_toml_with(section) {
        Err(RobotConfigLoadError::Invalid { key, .. }) => key,
        other => panic!("not refused by key: {other:?}"),
    };
    assert_eq!(key("\n[collision]\nfoot_radius_m = -0.02\n"), "collision.foot_radius_m");
    assert_eq!(key("\n[collision]\nbody_size_m = [0.6, 0.0, 0.2]\n"), "collision.body_size_m");
    assert_eq!(key("\n[collision]\nbody_size_m = [0.6, 0.3, 0.2]\nbody_center_m = [0.0, nan, 0.0]\n"), "collision.body_center_m");
    let err = llama_toml_with("\n[collision]\nfoot_radius = 0.02\n").unwrap_err();
    assert!(err.to_string().contains("foot_radius"), "{err}");
}
