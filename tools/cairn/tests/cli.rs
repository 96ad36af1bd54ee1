//! The `cairn` CLI end to end: `cairn up` runs a launch file; `status`, `topics`, `echo`, `hz`
//! and `request` talk to it; `record` and `info` write and read a recording.

use std::process::{Command, Output};
use std::time::Duration;

use cairn_tests::{poll, signal, Scope};

const LAUNCH: &str = r#"
deployment = "placeholder"
[[process]]
name = "medium"
command = "cairn-pulse"
args = ["--channel", "test/pulse_medium"]
[[process.publishes]]
channel = "test/pulse_medium"
[[process]]
name = "slow"
command = "cairn-pulse"
args = ["--channel", "test/pulse_slow"]
[[process.publishes]]
channel = "test/pulse_slow"
"#;

/// The demo's controller config, `cairn replay`'s default (relative to the workspace root).
const DEMO_CONTROLLER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy/demo-controller.toml");

fn cairn(scope: &Scope, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cairn")).arg("--deployment").arg(scope.deployment.name()).args(args).output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn the_cli_runs_a_deployment_and_looks_inside_it() {
    let mut scope = Scope::new("cli");
    let launch = scope.write("launch.toml", LAUNCH);
    let mut up = Command::new(env!("CARGO_BIN_EXE_cairn"));
    up.args(["--deployment", scope.deployment.name(), "up", "--quiet"]).arg(&launch);
    let up_pid = scope.spawn(up);

    let running = poll(Duration::from_secs(10), || {
        let o = cairn(&scope, &["status", "--json", "--timeout-s", "0.5"]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).ok()?;
        let procs = v["processes"].as_array()?;
        (procs.len() == 2 && procs.iter().all(|p| p["state"] == 2)).then_some(v)
    });
    assert!(running.is_some(), "both processes running");

    let topics = stdout(&cairn(&scope, &["topics"]));
    assert!(topics.contains("test/pulse_medium") && topics.contains("cairn/Pulse/v1"), "{topics}");

    let echo = cairn(&scope, &["echo", "test/pulse_slow", "-n", "2"]);
    let lines: Vec<serde_json::Value> = stdout(&echo).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);
    assert!(lines[1]["header"]["seq"].as_u64() > lines[0]["header"]["seq"].as_u64());

    let hz = stdout(&cairn(&scope, &["hz", "test/pulse_medium", "-n", "1", "--window-s", "1"]));
    let rate: f64 = hz.split(": ").nth(1).and_then(|r| r.split(' ').next()).and_then(|r| r.parse().ok()).unwrap_or(0.0);
    assert!((80.0..120.0).contains(&rate), "100 Hz channel measured at {hz}");

    let recording = scope.dir.join("cli.mcap");
    let rec = cairn(&scope, &["record", "-o", recording.to_str().unwrap(), "--duration-s", "1.5"]);
    assert!(rec.status.success(), "{}", String::from_utf8_lossy(&rec.stderr));
    let info = cairn(&scope, &["info", "--json", recording.to_str().unwrap()]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["end"], "complete");
    let medium = info["channels"].as_array().unwrap().iter().find(|c| c["topic"] == "test/pulse_medium").expect("recorded");
    assert!(medium["messages"].as_u64().unwrap() > 100, "{medium}");
    // A recording without a controller cannot be replayed: exit 2, naming the channel.
    let o = cairn(&scope, &["replay", recording.to_str().unwrap(), "--config", DEMO_CONTROLLER]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("the recording has no `controller/status` channel"), "{}", String::from_utf8_lossy(&o.stderr));

    let stop = cairn(&scope, &["request", "stop", "slow"]);
    assert!(stop.status.success(), "{}", String::from_utf8_lossy(&stop.stderr));
    let stopped = poll(Duration::from_secs(5), || {
        let v: serde_json::Value = serde_json::from_slice(&cairn(&scope, &["status", "--json"]).stdout).ok()?;
        let slow = v["processes"].as_array()?.iter().find(|p| p["name"] == "slow")?.clone();
        (slow["state"] == 0).then_some(slow)
    });
    assert!(stopped.is_some(), "slow stopped on request and not restarted");
    let start = cairn(&scope, &["request", "start", "slow"]);
    assert!(stdout(&start).contains("started slow"), "{}", String::from_utf8_lossy(&start.stderr));
    let unknown = cairn(&scope, &["request", "stop", "nobody"]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("no process `nobody` in the launch file"));
    // A swap to a binary: only a role's member can be swapped (the supervisor says why).
    let pulse = std::path::absolute(cairn_tests::binary_path("cairn-pulse")).unwrap();
    let roleless = cairn(&scope, &["swap", "medium", "--to", pulse.to_str().unwrap()]);
    assert_eq!(roleless.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&roleless.stderr).contains("`medium` has no role"), "{}", String::from_utf8_lossy(&roleless.stderr));

    signal(up_pid, libc::SIGINT);
    let status = scope.wait_exit(up_pid, Duration::from_secs(10)).expect("cairn up stops on Ctrl-C");
    assert!(status.success(), "{status:?}");
    assert!(scope.deployment.leftover_files().is_empty(), "left: {:?}", scope.deployment.leftover_files());
}

#[test]
fn unknown_channels_and_missing_files_are_refused_clearly() {
    let scope = Scope::new("cli-bad");
    let o = cairn(&scope, &["echo", "no/such/channel"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`no/such/channel` is not a registered channel"));
    let o = cairn(&scope, &["info", "/nonexistent/file.mcap"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/file.mcap"));
    let o = cairn(&scope, &["swap", "planner", "--to", "/nonexistent/cairn-planner"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`/nonexistent/cairn-planner` is not a file"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = cairn(&scope, &["replay", "/nonexistent/file.mcap", "--config", DEMO_CONTROLLER]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/file.mcap"));
    // No supervisor answering is a failure of the run, not of the arguments.
    let o = cairn(&scope, &["status", "--timeout-s", "0.2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no health sample from a supervisor"));
}

#[test]
fn check_urdf_loads_a_published_description_and_prints_each_merged_body() {
    // ANYmal C as published: the hatch (0.142 kg, principal moments about -8e-19, 1e-19, 0.003)
    // is round-off on a rank-one inertia and merges into the base; it loads with a warning.
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/anymal_c/anymal_c.urdf");
    let o = Command::new(env!("CARGO_BIN_EXE_cairn")).args(["check-urdf", urdf]).output().unwrap();
    let text = stdout(&o);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("13 bodies, 12 movable joints"), "{text}");
    assert!(text.contains("warning: link `hatch`: 2 of its principal moments"), "{text}");
    let knee = text.lines().find(|l| l.trim_start().starts_with("LF_SHANK via revolute `LF_KFE`")).unwrap_or_else(|| panic!("{text}"));
    assert!(knee.contains("principal moments [") && knee.contains("merged links [\"LF_shank_fixed\", \"LF_FOOT\"]"), "{knee}");
    // A massless moving leaf is refused naming its joint and link.
    let dir = std::env::temp_dir().join(format!("cairn-check-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let leaf = dir.join("leaf.urdf");
    std::fs::write(&leaf, r#"<robot name="r"><link name="base"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link><link name="arm"/><joint name="j" type="continuous"><parent link="base"/><child link="arm"/></joint></robot>"#).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cairn")).arg("check-urdf").arg(&leaf).output().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(!o.status.success());
    assert!(stdout(&o).contains("error: joint `j` moves link `arm`, which with everything it carries has no inertia"), "{}", stdout(&o));
}

#[test]
fn echo_saves_one_planar_regions_sample_in_the_planners_json_format() {
    let scope = Scope::new("cli-save");
    let course = cairn_sim::Course::find("stepping-stones").unwrap();
    let regions = cairn_sim::course_planar_regions(&course).unwrap();
    let rt = cairn_runtime::Runtime::new(scope.deployment.clone(), "test-regions").unwrap();
    let mut publisher = rt.publisher(&shared_types::channels::PLANAR_REGIONS).unwrap();
    let out = scope.dir.join("regions.json");
    let mut child = spawn_echo_save(&scope, "perception/planar_regions", &out);
    let status = loop {
        publisher
            .publish(|s| {
                s.len = regions.len;
                s.regions.copy_from_slice(&regions.regions);
            })
            .unwrap();
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
    let loaded = cairn_planner::regions_file::load_json(&out).unwrap();
    assert_eq!(loaded.len, 19);
    for k in 0..19 {
        assert_eq!(bytemuck::bytes_of(&loaded.regions[k]), bytemuck::bytes_of(&regions.regions[k]), "region {k}");
    }
    let o = cairn(&scope, &["echo", "controller/status", "--save", "x.json"]);
    assert_eq!(o.status.code(), Some(2), "a bad argument");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--save writes planar regions") && err.contains("controller/status"), "{err}");
    // A deployment with no map published: no sample is a failure of the run.
    let empty = Scope::new("cli-save-none");
    let o = cairn(&empty, &["echo", "perception/planar_regions", "--save", "y.json", "--timeout-s", "0.3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no sample on perception/planar_regions within 0.3 s"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn echo_saves_one_point_cloud_sample_as_pcd() {
    let scope = Scope::new("cli-save-cloud");
    let rt = cairn_runtime::Runtime::new(scope.deployment.clone(), "test-cloud").unwrap();
    let mut publisher = rt.publisher(&shared_types::channels::POINT_CLOUD).unwrap();
    // A sweep that does not fill the sample: only its `len` points are saved.
    let points: Vec<[f32; 4]> = (0..1500).map(|i| {
        let a = i as f32 * 0.01;
        [3.0 * a.cos(), 3.0 * a.sin(), -0.4 + 1e-4 * i as f32, 0.5]
    }).collect();
    let pose = shared_types::Pose { position_m: [1.5, -0.25, 0.62], orientation_xyzw: [0.0, 0.0, 0.38268343236508984, 0.9238795325112867] };
    let out = scope.dir.join("sweep.pcd");
    let mut child = spawn_echo_save(&scope, "sensors/point_cloud", &out);
    let status = loop {
        publisher
            .publish(|s| {
                s.len = points.len() as u32;
                s.world_pose_sensor = pose;
                s.points_sensor[..points.len()].copy_from_slice(&points);
                // Beyond `len`: not part of the sweep.
                s.points_sensor[points.len()] = [9.0, 9.0, 9.0, 0.0];
            })
            .unwrap();
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
    let cloud = cairn_perception::io::read_cloud(&out).unwrap();
    let want: Vec<[f32; 3]> = points.iter().map(|p| [p[0], p[1], p[2]]).collect();
    assert_eq!(cloud.points, want);
    assert_eq!((cloud.non_finite, cloud.viewpoint), (0, Some(pose)));
    // A point cloud is saved as PCD only; a name that says otherwise is a bad argument.
    let o = cairn(&scope, &["echo", "sensors/point_cloud", "--save", "sweep.json", "--timeout-s", "0.1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("name the file FILE.pcd"), "{}", String::from_utf8_lossy(&o.stderr));
    let empty = Scope::new("cli-save-cloud-none");
    let o = cairn(&empty, &["echo", "sensors/point_cloud", "--save", "none.pcd", "--timeout-s", "0.3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no sample on sensors/point_cloud within 0.3 s (is the simulator or a LIDAR driver running?)"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn plan_refuses_bad_input_with_exit_2_naming_it() {
    let scope = Scope::new("cli-plan-bad");
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_cairn")).arg("plan").args(args).output().unwrap();
    let stderr = |o: &Output| String::from_utf8_lossy(&o.stderr).into_owned();
    let o = run(&["--course", "no-such-course"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no-such-course"), "{}", stderr(&o));
    let bad = scope.write("bad.json", "{\n  \"frame\": \"world\"\n  \"regions\": []\n}\n");
    let o = run(&["--regions", bad.to_str().unwrap(), "--start", "0,0,0", "--goal", "1,0,0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bad.json:3:"), "file, line: {}", stderr(&o));
    let empty = scope.write("empty.json", "{\"frame\": \"world\", \"regions\": []}");
    let o = run(&["--regions", empty.to_str().unwrap(), "--goal", "1,0,0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--regions needs --start"), "{}", stderr(&o));
    let o = run(&["--regions", empty.to_str().unwrap(), "--start", "0,0,0", "--goal", "1,0,0"]);
    assert_eq!(o.status.code(), Some(2), "a start over no region is bad input");
    assert!(stderr(&o).contains("over no planar region"), "{}", stderr(&o));
    let o = run(&["--course", "stepping-stones", "--start", "1,2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("X,Y,YAW"), "{}", stderr(&o));
}

/// `cairn plan`'s JSON report.
fn plan_json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}\n{}", stdout(o), String::from_utf8_lossy(&o.stderr)))
}

#[test]
fn plan_crosses_the_stepping_stones_and_draws_it() {
    let scope = Scope::new("cli-plan");
    let png = scope.dir.join("stones.png");
    let o = Command::new(env!("CARGO_BIN_EXE_cairn")).args(["plan", "--course", "stepping-stones", "--json", "--png"]).arg(&png).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v = plan_json(&o);
    assert_eq!(v["partial"], false);
    let steps = v["steps"].as_array().unwrap();
    assert!(steps.len() >= 32, "at least two steps a leg over 8 pairs of stones: {}", steps.len());
    let course = cairn_sim::Course::find("stepping-stones").unwrap();
    let stones = 2..=course.boxes.len() as u64 - 1;
    for s in steps {
        let x = s["touchdown_world_m"][0].as_f64().unwrap();
        let region = s["region_id"].as_u64().unwrap();
        assert_ne!(region, 0, "never on the ground between the stones: {s}");
        if (0.85..4.1).contains(&x) {
            assert!(stones.contains(&region), "between the platforms only on stones: {s}");
        }
        assert!(s["touchdown_s"].as_f64() > s["lift_off_s"].as_f64());
    }
    // The final stance (each leg's last touchdown) is centred on the goal's: the goal base
    // pose plus the nominal feet's centroid offset (0.045 m ahead on LLAMA), within the
    // planner's 0.15 m tolerance.
    let last = |q: u64| steps.iter().rev().find(|s| s["quadrant"].as_u64() == Some(q)).map(|s| [0, 1].map(|k| s["touchdown_world_m"][k].as_f64().unwrap()));
    let feet: Vec<[f64; 2]> = (0..4).map(|q| last(q).expect("every leg steps")).collect();
    let centre = [0, 1].map(|k| feet.iter().map(|f| f[k]).sum::<f64>() / 4.0);
    let robot = cairn_robots::config::load_robot(&cairn_sim::config::default_robot_config(), None).unwrap();
    let offset = cairn_robots::nominal::nominal_feet_base_m(&robot).iter().map(|f| f.x).sum::<f64>() / 4.0;
    assert!((centre[0] - course.goal.xy_m[0] - offset).hypot(centre[1] - course.goal.xy_m[1]) < 0.15, "{centre:?}");
    assert!(v["stats"]["expanded"].as_u64() > Some(0));
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
}

#[test]
fn plan_over_a_gap_beyond_reach_exits_1_with_the_reason() {
    let scope = Scope::new("cli-plan-gap");
    // The stepping-stones platforms without the stones or the ground: 3.3 m apart.
    let course = cairn_sim::Course::find("stepping-stones").unwrap();
    let all = cairn_sim::course_planar_regions(&course).unwrap();
    let mut two: Box<shared_types::PlanarRegions> = bytemuck::zeroed_box();
    two.regions[0] = all.regions[1];
    two.regions[1] = all.regions[all.len as usize - 1];
    two.len = 2;
    let file = scope.dir.join("gap.json");
    cairn_planner::regions_file::save_json(&two, &file).unwrap();
    let png = scope.dir.join("gap.png");
    let started = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_cairn")).args(["plan", "--regions"]).arg(&file).args(["--start", "0,0,0", "--goal", "4.93,0,0", "--png"]).arg(&png).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no plan:") && err.contains("within reach"), "{err}");
    assert!(started.elapsed() < Duration::from_secs(10), "well within the time limit");
    assert!(png.exists(), "the picture is drawn without a plan too");
}

/// `cairn segment`'s JSON report, or a panic with what it printed.
fn segment_json(o: &Output) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stdout(o)))
}

fn clouds(name: &str) -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../services/perception/tests/data/clouds/").to_string() + name
}

#[test]
fn segment_finds_the_stairs_levels_and_draws_them() {
    let scope = Scope::new("cli-segment");
    let png = scope.dir.join("stairs.png");
    // An elevation map in the odometry frame: seen from 3 m over its near edge (the perception
    // crate's tests/real_clouds.rs says why), its levels measured at 0.598, 0.768, 0.937, 1.101
    // and 1.275 m.
    let o = Command::new(env!("CARGO_BIN_EXE_cairn")).args(["segment", "--cloud", &clouds("anymal_stairs_06.pcd"), "--pose", "1,0.8,3,0,0,0,1", "--json", "--png"]).arg(&png).output().unwrap();
    let v = segment_json(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("read 107772 points") && err.contains("as 2 sweeps") && err.contains("sweep 2/2"), "progress on stderr: {err}");
    assert_eq!((v["cloud"]["points"].as_u64(), v["sensor_source"].as_str()), (Some(107_772), Some("pose")));
    let sweeps = v["sweeps"].as_array().unwrap();
    assert_eq!(sweeps.iter().map(|s| s["points"].as_u64().unwrap()).collect::<Vec<_>>(), vec![65_536, 42_236]);
    let stages: Vec<f64> = v["stage_us"].as_array().unwrap().iter().map(|s| s.as_f64().unwrap()).collect();
    assert!(stages.len() == 5 && stages.iter().all(|&s| s > 0.0), "{stages:?}");
    assert!((stages.iter().sum::<f64>() - v["total_us"].as_f64().unwrap()).abs() < 1e-6);
    let regions = v["regions"].as_array().unwrap();
    let f = |r: &serde_json::Value, key: &str, k: usize| r[key][k].as_f64().unwrap();
    for z in [0.598, 0.768, 0.937, 1.101, 1.275] {
        let level = regions.iter().find(|r| r["tilt_deg"].as_f64() < Some(4.0) && f(r, "normal", 2) > 0.0 && r["area_m2"].as_f64() > Some(0.08) && (f(r, "centroid_m", 2) - z).abs() < 0.02);
        let r = level.unwrap_or_else(|| panic!("no level at {z}: {}", stdout(&o)));
        let hull = r["hull_m"].as_array().unwrap();
        assert!(hull.len() >= 3 && !r["polygons_m"].as_array().unwrap().is_empty());
        assert!(hull.iter().all(|p| (p[2].as_f64().unwrap() - z).abs() < 0.06), "the hull on the level at {z}: {r}");
    }
    let areas: Vec<f64> = regions.iter().map(|r| r["area_m2"].as_f64().unwrap()).collect();
    assert!(areas.windows(2).all(|w| w[0] >= w[1]), "the largest first");
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

#[test]
fn segment_places_the_sensor_as_asked_and_refuses_bad_clouds_with_exit_2() {
    let scope = Scope::new("cli-segment-bad");
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_cairn")).arg("segment").args(args).output().unwrap();
    // A 1.2 m floor 1 m below a sensor whose pose (the VIEWPOINT) is 1 m up: the floor is at
    // z 0 placed with the viewpoint, at z -1 in the file's own frame.
    let floor: Vec<[f32; 3]> = (0..3600).map(|i| [(i % 60) as f32 * 0.02 - 0.59, (i / 60) as f32 * 0.02 - 0.59, -1.0]).collect();
    let view = shared_types::Pose { position_m: [0.0, 0.0, 1.0], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
    let file = scope.dir.join("floor.pcd");
    cairn_perception::io::write_pcd(&file, &floor, Some(&view)).unwrap();
    let height = |args: &[&str]| {
        let v = segment_json(&run(&[&["--cloud", file.to_str().unwrap(), "--json"], args].concat()));
        assert_eq!(v["regions"].as_array().unwrap().len(), 1, "{v}");
        v["regions"][0]["centroid_m"][2].as_f64().unwrap()
    };
    assert!((height(&["--viewpoint"]) - 0.0).abs() < 1e-4);
    assert!((height(&[]) + 1.0).abs() < 1e-4);
    assert!((height(&["--pose", "0,0,-3,0,0,0,1"]) + 1.0).abs() < 1e-4, "a pose moves no point");
    let stderr = |o: &Output| String::from_utf8_lossy(&o.stderr).into_owned();
    let malformed = scope.write("malformed.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
    let empty = scope.write("empty.xyz", "");
    let xyz = scope.write("one.xyz", "1 2 3\n");
    let wrong = scope.write("cloud.las", "");
    for (args, says) in [
        (vec!["--cloud", malformed.to_str().unwrap()], "malformed.pcd: header line"),
        (vec!["--cloud", "/nonexistent/cloud.ply"], "/nonexistent/cloud.ply: cannot read"),
        (vec!["--cloud", wrong.to_str().unwrap()], "cloud.las: unknown point-cloud extension"),
        (vec!["--cloud", empty.to_str().unwrap()], "empty.xyz: no finite point"),
        (vec!["--cloud", xyz.to_str().unwrap(), "--viewpoint"], "one.xyz: --viewpoint, but the file has no VIEWPOINT"),
        (vec!["--cloud", xyz.to_str().unwrap(), "--pose", "0,0,0,0,0,0,2"], "norm 2"),
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
}

/// `cairn echo CHANNEL --save OUT --timeout-s 20` on the scope's deployment, stderr piped.
fn spawn_echo_save(scope: &Scope, channel: &str, out: &std::path::Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_cairn"))
        .args(["--deployment", scope.deployment.name(), "echo", channel, "--save"])
        .arg(out)
        .args(["--timeout-s", "20"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}
