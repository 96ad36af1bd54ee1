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
}

/// Runs `cairn check-urdf`.
pub fn run(args: CheckUrdfArgs) -> anyhow::Result<()> {
    let loaded = cairn_robots::load_urdf_file(&args.file);
    let report = cairn_robots::report::check_urdf_report(&args.file.display().to_string(), &loaded);
    print!("{}", report.text);
    if !report.ok {
        anyhow::bail!("{} did not load", args.file.display());
    }
    Ok(())
}
