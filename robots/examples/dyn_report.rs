//! `dyn_report URDF STATES.json`: prints the `cairn dyn` JSON report without the CLI crate.
//! The Pinocchio cross-check (`tools/pinocchio_crosscheck.py`) runs this.

use std::process::ExitCode;

fn run(urdf: &str, states: &str) -> Result<String, String> {
    let loaded = cairn_robots::load_urdf_file(urdf).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(states).map_err(|e| format!("cannot read {states}: {e}"))?;
    let states: cairn_robots::report::DynStates =
        serde_json::from_str(&text).map_err(|e| format!("{states}: {e}"))?;
    let report = cairn_robots::report::dyn_report(&loaded.model, &states).map_err(|e| e.to_string())?;
    serde_json::to_string(&report).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 2 {
        eprintln!("usage: dyn_report URDF STATES.json");
        return ExitCode::from(2);
    }
    match run(&args[0], &args[1]) {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
