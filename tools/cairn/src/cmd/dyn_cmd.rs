//! `cairn dyn`: rigid-body dynamics of a floating-base URDF at given states, printed as JSON.
//!
//! Thin shell: reads the files and prints. The report itself is
//! `cairn_robots::report::dyn_report`, tested in `robots/tests/`.

use std::path::PathBuf;

use anyhow::Context;

/// Print M, nle, rnea, aba, com, vcom, Ag, dAg_v and per-foot pos, J_lin, acc_drift_lin as JSON.
///
/// Conventions (Pinocchio's free flyer): q = [base position in world, base quaternion x y z w,
/// joints]; v = [base linear velocity in base frame, base angular velocity in base frame,
/// joints]; joints in the order of `joint_names`. Foot quantities are world-aligned.
#[derive(clap::Args, Debug)]
pub struct DynArgs {
    /// URDF of a floating-base robot (its root link becomes the floating base).
    #[arg(long)]
    pub urdf: PathBuf,
    /// Robot TOML, validated against the URDF; its feet become frames usable in `feet`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// JSON: {"joint_names": [...], "feet": [...], "samples": [{"q", "v", "a", "tau"}]};
    /// `feet` names frames or links, `tau` holds joint torques (the base wrench is zero).
    #[arg(long)]
    pub states: PathBuf,
    /// Indent the JSON output.
    #[arg(long)]
    pub pretty: bool,
}

/// Runs `cairn dyn`.
pub fn run(args: DynArgs) -> anyhow::Result<()> {
    let (model, findings) = cairn_robots::report::load_dyn_model(&args.urdf, args.config.as_deref())
        .with_context(|| format!("loading {}", args.urdf.display()))?;
    for finding in &findings {
        eprintln!("{}: {finding}", args.urdf.display());
    }
    let text = std::fs::read_to_string(&args.states)
        .with_context(|| format!("reading {}", args.states.display()))?;
    let states: cairn_robots::report::DynStates =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", args.states.display()))?;
    let report = cairn_robots::report::dyn_report(&model, &states)
        .with_context(|| format!("evaluating {}", args.states.display()))?;
    let json = if args.pretty { serde_json::to_string_pretty(&report)? } else { serde_json::to_string(&report)? };
    println!("{json}");
    Ok(())
}
