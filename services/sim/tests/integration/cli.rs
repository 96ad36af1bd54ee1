//! The `cairn-sim` command line, where it fails before touching shared memory: a bad config or
//! course exits 2 (the README's exit rule) with the key or the course named.

use cairn_tests::Scope;

#[test]
fn a_config_with_an_unknown_key_stops_the_simulator_with_exit_2_and_the_key_named() {
    let scope = Scope::new("sim-cli-key");
    let config = scope.write("sim.toml", "[physics]\nsubstepz = 2\n");
    let stderr = scope.run_refused(scope.command(env!("CARGO_BIN_EXE_cairn-sim")).arg("--config").arg(&config));
    assert!(stderr.contains("key `physics.substepz`: unknown field `substepz`"), "{stderr}");
}

#[test]
fn an_unknown_course_stops_the_simulator_with_exit_2_and_the_course_named() {
    let scope = Scope::new("sim-cli-course");
    let stderr = scope.run_refused(scope.command(env!("CARGO_BIN_EXE_cairn-sim")).args(["--course", "no-such-course"]));
    assert!(stderr.contains("`no-such-course` is neither a course file nor one of the named courses"), "{stderr}");
}
