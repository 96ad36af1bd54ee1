//! Independent cross-check against Pinocchio (PyPI `pin`): runs tools/pinocchio_crosscheck.py
//! on the LLAMA URDF, the A1 fixture, a synthetic tree with rpy origins, unaligned axes,
//! prismatic and continuous joints, ANYmal C as published (a rank-one hatch with round-off
//! moments, cameras breaking the triangle inequality, an IMU, 1 g links on every movable joint)
//! and a synthetic tree of zero-inertia sensor and contact links, rods and point-mass bodies;
//! every quantity must agree to 1e-9 relative.
//!
//! Installs `pin` with pip when python3 cannot import it. Without network (pip fails) it says
//! plainly why and returns, unless CAIRN_REQUIRE_PINOCCHIO=1, which makes that a failure (CI).

use std::process::Command;

use crate::common::*;

fn python_has_pinocchio() -> bool {
    Command::new("python3").args(["-c", "import pinocchio"]).output().is_ok_and(|o| o.status.success())
}

#[test]
fn dynamics_agree_with_pinocchio_on_llama_a1_a_skewed_tree_anymal_c_and_sensor_links() {
    let required = std::env::var("CAIRN_REQUIRE_PINOCCHIO").is_ok_and(|v| v == "1");
    if !python_has_pinocchio() {
        let pip = Command::new("python3").args(["-m", "pip", "install", "--quiet", "pin"]).output();
        let why = match &pip {
            Err(e) => Some(format!("python3 could not be run: {e}")),
            Ok(o) if !o.status.success() => Some(format!(
                "`python3 -m pip install pin` failed (no network?): {}",
                String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("")
            )),
            Ok(_) if !python_has_pinocchio() => Some("pin installed but `import pinocchio` still fails".to_string()),
            Ok(_) => None,
        };
        if let Some(why) = why {
            assert!(!required, "CAIRN_REQUIRE_PINOCCHIO=1 but Pinocchio is unavailable: {why}");
            println!("SKIPPED Pinocchio cross-check: {why}");
            return;
        }
    }
    let example = example_binary("dyn_report");
    let root = robots_dir().parent().unwrap().to_path_buf();
    let out = Command::new("python3")
        .current_dir(&root)
        .arg(root.join("tools/pinocchio_crosscheck.py"))
        .args(["--samples", "10", "--ours"])
        .arg(&example)
        .arg("--urdf")
        .arg(robots_dir().join("llama/llama.urdf"))
        .args(["--feet", "fl_foot", "fr_foot", "hl_foot", "hr_foot", "--urdf"])
        .arg(robots_dir().join("fixtures/a1.urdf"))
        .args(["--feet", "FR_foot", "FL_foot", "RR_foot", "RL_foot", "--urdf"])
        .arg(robots_dir().join("fixtures/skewed_tree.urdf"))
        .args(["--feet", "sensor", "link11", "link3", "--urdf"])
        .arg(robots_dir().join("anymal_c/anymal_c.urdf"))
        .args(["--feet", "LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT", "--urdf"])
        .arg(robots_dir().join("fixtures/sensor_links.urdf"))
        .args(["--feet", "FL_contact", "FR_contact", "trunk_imu"])
        .output()
        .expect("python3 runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(out.status.success(), "cross-check failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("cross-check passed"), "{stdout}");
}
