//! `cairn trial`: the controller's named trials on terrain (slopes, turns, speed, pushes), each
//! walked in the lockstep loop (simulator, motor-driver core and controller in one process) on
//! every seed asked for, one report line each and a summary per trial.
//!
//! Thin shell: the trials are `cairn_lockstep::trial`, the walk and its figures
//! `cairn_lockstep::walk`.

use anyhow::Context;
use cairn_lockstep::trial::{trial, TrialOutcome, TRIALS};

/// Arguments of `cairn trial`.
#[derive(clap::Args, Debug)]
pub struct TrialArgs {
    /// Trials to run (default: every trial); `--list` names them.
    pub names: Vec<String>,
    /// Seeds: `N`, `A-B` or a comma-separated list of those.
    #[arg(long, default_value = "1-5")]
    pub seeds: String,
    /// List the trials and exit.
    #[arg(long)]
    pub list: bool,
}

/// Some trial runs did not succeed (a failure of the run: exit 1).
#[derive(Debug, thiserror::Error)]
#[error("{failed} of {runs} trial runs did not succeed")]
pub struct TrialsFailedError {
    /// Runs that failed.
    pub failed: usize,
    /// Runs in all.
    pub runs: usize,
}

/// The seeds of `text` (`N`, `A-B`, comma-separated).
fn parse_seeds(text: &str) -> anyhow::Result<Vec<u64>> {
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim) {
        let parse = |s: &str| s.trim().parse::<u64>().with_context(|| format!("--seeds: `{s}` is not a seed (a whole number)"));
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (parse(a)?, parse(b)?);
                anyhow::ensure!(a <= b, "--seeds: the range `{part}` is empty");
                seeds.extend(a..=b);
            }
            None => seeds.push(parse(part)?),
        }
    }
    Ok(seeds)
}

/// Runs `cairn trial`.
pub fn run(args: TrialArgs) -> anyhow::Result<()> {
    if args.list {
        for t in TRIALS {
            println!("{:28} {}", t.name, t.about);
        }
        return Ok(());
    }
    let seeds = parse_seeds(&args.seeds)?;
    let trials = if args.names.is_empty() { TRIALS.iter().collect() } else { args.names.iter().map(|n| trial(n)).collect::<Result<Vec<_>, _>>()? };
    let (mut runs, mut failed) = (0, 0);
    for t in trials {
        let mut outcomes: Vec<TrialOutcome> = Vec::with_capacity(seeds.len());
        for &seed in &seeds {
            let o = t.run(seed)?;
            println!("{} seed {seed}: {} {}", t.name, if o.success { "success" } else { "FAILURE" }, o.report);
            if let Some(s) = &o.steps {
                println!("{} seed {seed}: {s}", t.name);
            }
            if let Some(g) = &o.goal {
                println!("{} seed {seed}: {g}", t.name);
            }
            outcomes.push(o);
        }
        let ok = outcomes.iter().filter(|o| o.success).count();
        println!("{}: {ok}/{} seeds succeeded ({})\n", t.name, outcomes.len(), t.about);
        runs += outcomes.len();
        failed += outcomes.len() - ok;
    }
    if failed > 0 {
        return Err(TrialsFailedError { failed, runs }.into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_seeds;

    #[test]
    fn seeds_are_numbers_ranges_and_lists_of_them() {
        assert_eq!(parse_seeds("3").unwrap(), [3]);
        assert_eq!(parse_seeds("1-3,7").unwrap(), [1, 2, 3, 7]);
        assert!(parse_seeds("5-1").unwrap_err().to_string().contains("empty"));
        assert!(parse_seeds("x").unwrap_err().to_string().contains("`x` is not a seed"));
    }
}
