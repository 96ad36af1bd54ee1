//! `cairn sim`: look at the simulator's courses.
//!
//! Thin shell: the picture is `cairn_sim::render::top_view_png`, tested in `services/sim/tests/`.

use std::path::PathBuf;

use anyhow::Context;

/// The simulator's courses.
#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: SimCommand,
}

/// `cairn sim` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum SimCommand {
    /// Render a course from above to a PNG (100 px/m; height coloured blue to red, floor grey,
    /// 1 m grid, start green, goal red) to check it against the paper's description.
    Show(ShowArgs),
}

/// Arguments of `cairn sim show`.
#[derive(clap::Args, Debug)]
pub struct ShowArgs {
    /// A named course (stepping-stones, slope-trot, gym-platform, rock-field, blind-rocks,
    /// flat-trot) or a course file.
    pub course: String,
    /// Show the randomised variant drawn with this seed instead of the course itself.
    #[arg(long)]
    pub seed: Option<u64>,
    /// PNG to write; default `COURSE.png` (or `COURSE-SEED.png`) in the current directory.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Runs `cairn sim`.
pub fn run(args: SimArgs) -> anyhow::Result<()> {
    match args.command {
        SimCommand::Show(a) => show(a),
    }
}

fn show(args: ShowArgs) -> anyhow::Result<()> {
    let mut course = cairn_sim::Course::find(&args.course)?;
    if let Some(seed) = args.seed {
        course = course.randomized(seed);
    }
    let stem = std::path::Path::new(&args.course).file_stem().map_or_else(|| args.course.clone(), |s| s.to_string_lossy().into_owned());
    let output = args.output.unwrap_or_else(|| PathBuf::from(match args.seed {
        Some(s) => format!("{stem}-{s}.png"),
        None => format!("{stem}.png"),
    }));
    let view = cairn_sim::render::top_view_png(&course, &output).with_context(|| format!("rendering {}", course.name))?;
    println!(
        "{}: {} x {} px ({:.2} x {:.2} m) written to {}",
        course.name,
        view.width,
        view.height,
        view.width as f64 * view.pixel_m,
        view.height as f64 * view.pixel_m,
        output.display()
    );
    Ok(())
}
