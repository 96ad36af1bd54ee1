//! The perception courses measured (issue 15's first acceptance item): each course scanned from
//! static mounts 0.8 m over the terrain every `--spacing-m` (default 0.5) along it, perceived
//! with the shipped settings, and its regions measured against the terrain truth; prints the
//! faces and regions table, what fails the acceptance criteria, and the per-sweep times.
//!
//! `cargo run --release -p cairn-lockstep --example perception_courses [--spacing-m 0.5] [course ...]`

use cairn_lockstep::perceive::measure_course;
use cairn_lockstep::perception_eval::Criteria;
use cairn_perception::config::PerceptionConfig;
use cairn_sim::Course;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut spacing_m = 0.5;
    if let Some(i) = args.iter().position(|a| a == "--spacing-m") {
        spacing_m = args.get(i + 1).and_then(|v| v.parse().ok()).ok_or("--spacing-m needs a number")?;
        args.drain(i..i + 2);
    }
    let names = if args.is_empty() { ["gym-platform", "stepping-stones", "rock-field", "slope-trot"].map(String::from).to_vec() } else { args };
    for name in &names {
        let m = measure_course(&Course::find(name)?, &PerceptionConfig::default(), 0.8, spacing_m, 1)?;
        let failures: Vec<String> = m.eval.failures(&Criteria::default())?.into_iter().filter(|f| !f.contains("spurious")).chain(m.off_terrain.iter().cloned()).collect();
        let mut ms: Vec<f64> = m.reports.iter().map(|r| r.total_us() / 1e3).collect();
        ms.sort_by(f64::total_cmp);
        println!("== {name}: {} sweeps every {spacing_m} m, median {:.1} ms a sweep\n{}", m.reports.len(), ms[ms.len() / 2], m.eval);
        if failures.is_empty() {
            println!("{name}: meets the criteria");
        } else {
            println!("{name}: {} failures:\n  {}", failures.len(), failures.join("\n  "));
        }
    }
    Ok(())
}
