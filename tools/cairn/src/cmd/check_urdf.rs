//! `cairn check-urdf`: load a URDF and print its tree, masses, limits and validation findings.
//!
//! Thin shell: the text is `cairn_robots::report::check_urdf_report`, tested in `robots/tests/`.

use std::path::PathBuf;

/// Print the kinematic tree (fixed joints merged), masses, joint limits and every warning;
/// exit non-zero when the URDF does not load, with the error naming the link or joint.
#[derive(clap::Args, Debug)]
pub struct CheckUrdfArgs {
    /// URDF file to check.
    pub file: PathBuf,
    /// Print the report as JSON (bodies, limits, findings, or the error) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `cairn check-urdf`.
pub fn run(args: CheckUrdfArgs) -> anyhow::Result<()> {
    let loaded = cairn_robots::load_urdf_file(&args.file);
    let source = args.file.display().to_string();
    let report = cairn_robots::report::check_urdf_report(&source, &loaded);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&cairn_robots::report::check_urdf_json(&source, &loaded))?);
    } else {
        print!("{}", report.text);
    }
    if !report.ok {
        anyhow::bail!("{} did not load", args.file.display());
    }
    Ok(())
}
