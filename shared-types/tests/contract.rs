//! The contract between processes: layouts are pinned, names unique, validation names fields,
//! and the layout descriptions decode what the types encode.

use shared_types::schema::{decode_json, Describe, TypeDesc};
use shared_types::*;

fn type_name_of<T: iceoryx2::prelude::ZeroCopySend>() -> &'static str {
    // SAFETY: `type_name` only returns a static string.
    unsafe { <T as iceoryx2::prelude::ZeroCopySend>::type_name() }
}

macro_rules! check_types {
    ($($t:ident: $size:expr, $align:expr;)*) => {{
        let mut seen = Vec::new();
        $(
            assert_eq!((core::mem::size_of::<$t>(), core::mem::align_of::<$t>()), ($size, $align),
                "layout of {} changed: update the pin deliberately and bump its /vN type name", stringify!($t));
            assert_eq!(type_name_of::<$t>(), <$t as Sample>::TYPE_NAME, "type_name attribute of {}", stringify!($t));
            let desc = <$t as Describe>::describe();
            assert_eq!(desc.described_bytes(), core::mem::size_of::<$t>(), "{} has undescribed bytes", stringify!($t));
            assert!(describe_type(<$t as Sample>::TYPE_NAME).is_some(), "{} missing from visit_type", stringify!($t));
            seen.push(<$t as Sample>::TYPE_NAME);
        )*
        let mut all = all_type_names();
        all.sort();
        seen.sort();
        assert_eq!(all, seen, "every sample type is pinned here and dispatched by visit_type");
    }};
}

#[test]
fn layouts_are_pinned_and_fully_described() {
    check_types! {
        JointState: 24 + 8 + 3 * 128 + 64, 8;
        JointCommand: 24 + 8 + 5 * 128 + 16, 8;
        Imu: 24 + 80, 8;
        CanFrameBatch: 24 + 8 + 64 * 16, 8;
        EthercatPdoBatch: 24 + 8 + 16 * 72, 8;
        PointCloud: 24 + 8 + 56 + 65_536 * 16, 8;
        PlanarRegions: 24 + 8 + 256 * (16 + 56 + 128 * 8 + 16 * 136), 8;
        HeightMap: 24 + 24 + 128 * 128 * 9, 8;
        PerceptionStatus: 24 + 4 * 8 + 7 * 8 + 3 * 8 + 10 * 4 + 96, 8;
        FootstepPlan: 24 + 24 + 64 * 72, 8;
        VelocityCommand: 24 + 32, 8;
        GoalPose: 24 + 48, 8;
        OperatorMode: 24 + 8, 8;
        EstimatorState: 24 + 56 + 48 + 96 + 8, 8;
        ControllerStatus: 24 + 96 + 192 + 32 + 32 + 7 * 24 + 8 + 8, 8;
        GroundTruth: 24 + 16 + 56 + 48 + 256 + 192, 8;
        SupervisorHealth: 24 + 16 + 16 * 64 + 32 * 112, 8;
        EStop: 24 + 72, 8;
        SupervisorRequest: 24 + 16 + 64 + 256, 8;
        SupervisorReply: 24 + 16 + 128, 8;
        RecorderStats: 24 + 24 + 32 * 72, 8;
        Pulse: 24 + 72, 8;
    }
}

#[test]
fn channel_names_are_unique_and_types_known() {
    let mut names: Vec<_> = channels::ALL.iter().map(|c| c.name).collect();
    names.sort();
    let n = names.len();
    names.dedup();
    assert_eq!(names.len(), n, "duplicate channel name in the registry");
    for c in channels::ALL {
        assert!(describe_type(c.type_name).is_some(), "{} has unknown type {}", c.name, c.type_name);
        assert!(c.name.len() < system::CHANNEL_NAME_CAPACITY, "{} does not fit a health entry", c.name);
        assert!(c.buffer >= 1);
        if c.rate_hz > 0.0 && c.deadline_ns > 0 {
            assert!(c.deadline_ns as f64 >= 1e9 / c.rate_hz, "{}: deadline shorter than one period", c.name);
        }
    }
    assert_eq!(channels::find("driver/joint_state").map(|c| c.type_name), Some("cairn/JointState/v1"));
    assert!(channels::find("no/such").is_none());
}

fn zeroed<T: bytemuck::Zeroable>() -> Box<T> {
    // Large samples would overflow a test thread's stack if built there.
    let layout = std::alloc::Layout::new::<T>();
    // SAFETY: T is Zeroable, so all-zero memory is a valid T; the layout is T's own.
    unsafe { Box::from_raw(std::alloc::alloc_zeroed(layout) as *mut T) }
}

#[test]
fn a_nan_in_a_command_is_refused_naming_the_field_and_joint() {
    let mut cmd = zeroed::<JointCommand>();
    cmd.len = 12;
    cmd.mode[..12].fill(JointMode::Impedance.code());
    assert_eq!(cmd.validate(), Ok(()));
    cmd.tau_ff_nm[3] = f64::NAN;
    let err = cmd.validate().unwrap_err();
    assert_eq!((err.field, err.index), ("tau_ff_nm", Some(3)));
    assert_eq!(err.to_string(), "JointCommand.tau_ff_nm[3] is NaN, not a finite number");
    // Values past `len` are not looked at.
    cmd.tau_ff_nm[3] = 0.0;
    cmd.tau_ff_nm[14] = f64::INFINITY;
    assert_eq!(cmd.validate(), Ok(()));
}

#[test]
fn a_length_above_capacity_is_refused_naming_the_field() {
    let mut cloud = zeroed::<PointCloud>();
    cloud.world_pose_sensor = Pose::IDENTITY;
    cloud.len = (MAX_POINTS + 1) as u32;
    let err = cloud.validate().unwrap_err();
    assert_eq!(err.to_string(), "PointCloud.len length 65537 exceeds the capacity 65536");
    let mut plan = zeroed::<FootstepPlan>();
    plan.len = 65;
    assert_eq!(plan.validate().unwrap_err().field, "len");
}

#[test]
fn out_of_range_values_and_unknown_codes_are_refused() {
    let mut cmd = zeroed::<JointCommand>();
    cmd.len = 1;
    cmd.kp_nm_per_rad[0] = -1.0;
    assert_eq!(cmd.validate().unwrap_err().to_string(), "JointCommand.kp_nm_per_rad[0] is -1, outside [0, 5000]");
    cmd.kp_nm_per_rad[0] = 10.0;
    cmd.mode[0] = 9;
    assert_eq!(cmd.validate().unwrap_err().to_string(), "JointCommand.mode[0] has unknown code 9");
    let mut imu = zeroed::<Imu>();
    assert!(matches!(imu.validate().unwrap_err().problem, Problem::NotUnitQuaternion { .. }));
    imu.orientation_world_xyzw = [0.0, 0.0, 0.0, 1.0];
    assert_eq!(imu.validate(), Ok(()));
}

#[test]
fn decoding_raw_bytes_with_the_schema_gives_the_values_back() {
    let mut js = zeroed::<JointState>();
    js.header = Header { stamp_ns: 42, seq: 7, writer_id: 9 };
    js.len = 2;
    js.q_rad[0] = 0.5;
    js.q_rad[1] = -1.25;
    js.q_rad[2] = 99.0; // past len: must not appear
    let v = decode_json(&JointState::describe(), bytemuck::bytes_of(&*js)).unwrap();
    assert_eq!(v["header"]["seq"], 7);
    assert_eq!(v["q_rad"], serde_json::json!([0.5, -1.25]));
    let mut health = zeroed::<SupervisorHealth>();
    health.process_len = 1;
    text::set(&mut health.processes[0].name, "controller");
    let v = decode_json(&SupervisorHealth::describe(), bytemuck::bytes_of(&*health)).unwrap();
    assert_eq!(v["processes"][0]["name"], "controller");
    assert!(decode_json(&JointState::describe(), &[0u8; 10]).is_err());
    // The schema serialises for the recorder.
    let schema = serde_json::to_string(&JointState::describe()).unwrap();
    assert!(schema.contains("\"q_rad\"") && schema.contains("\"len_field\":\"len\""));
    assert!(matches!(JointState::describe(), TypeDesc::Struct(_)));
}
