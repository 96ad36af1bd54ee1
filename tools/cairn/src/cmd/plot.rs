//! `cairn plot RUN.mcap`: the run's PNG plots (`cairn_report::write_plots`): top view, gait
//! timing, DCM/CoM and base height; prints the files written.

use std::path::PathBuf;

/// Arguments of `cairn plot`.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// The recording.
    pub file: PathBuf,
    /// Directory for the PNGs (created); default: the recording's name without `.mcap`, plus
    /// `-plots`, beside it.
    #[arg(long, short = 'o', value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Runs `cairn plot`.
pub fn run(args: PlotArgs) -> anyhow::Result<()> {
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = args.file.file_stem().map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
        args.file.with_file_name(format!("{stem}-plots"))
    });
    let rec = cairn_report::read(&args.file)?;
    for path in cairn_report::write_plots(&rec, &out)? {
        println!("{}", path.display());
    }
    Ok(())
}
