//! The `cairn-motor-driver` command line, where it fails before touching shared memory or a bus:
//! a bad config exits 2 (the README's exit rule) with the key named.

use cairn_tests::Scope;

#[test]
fn a_config_value_out_of_range_stops_the_driver_with_exit_2_and_the_key_named() {
    let scope = Scope::new("driver-cli-value");
    let config = scope.write("driver.toml", "backend = \"sim\"\ncommand_timeout_periods = 0\n");
    let stderr = scope.run_refused(scope.command(env!("CARGO_BIN_EXE_cairn-motor-driver")).arg("--config").arg(&config));
    assert!(stderr.contains("`command_timeout_periods`: must be at least 1"), "{stderr}");
}

#[test]
fn a_limit_for_a_joint_the_robot_does_not_have_stops_the_driver_with_exit_2_and_the_key_named() {
    let scope = Scope::new("driver-cli-joint");
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/llama/llama.toml");
    let config = scope.write("driver.toml", &format!("robot_config = {robot:?}\n[limits.tail]\ntorque_nm = 1.0\n"));
    let stderr = scope.run_refused(scope.command(env!("CARGO_BIN_EXE_cairn-motor-driver")).arg("--config").arg(&config));
    assert!(stderr.contains("`limits.tail`: `tail` is not a joint of the robot"), "{stderr}");
}
