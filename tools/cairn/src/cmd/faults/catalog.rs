//! The faults `cairn faults` injects (issue 17's list), their names on the command line, and
//! what each changes in a run's setup.

use serde::{Deserialize, Serialize};

/// One fault of the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Fault {
    /// No fault: the baseline, how often the walk itself fails in real time on this machine.
    Baseline,
    /// `kill -9` the active planner.
    KillPlanner,
    /// `kill -9` the perception process.
    KillPerception,
    /// `kill -9` the recorder.
    KillRecorder,
    /// `kill -9` the controller.
    KillController,
    /// SIGSTOP the controller for 50 ms, then SIGCONT.
    StopController,
    /// `kill -9` the motor-driver.
    KillDriver,
    /// 1 % of the bus frames dropped and 1 % corrupted, both directions, from the fault on.
    #[value(name = "bus-1")]
    #[serde(rename = "bus-1")]
    Bus1,
    /// 10 % dropped and 10 % corrupted.
    #[value(name = "bus-10")]
    #[serde(rename = "bus-10")]
    Bus10,
    /// NaN and out-of-range samples on every input channel of every process.
    NanInputs,
}

/// How long SIGSTOP holds the controller, s.
pub const STOP_S: f64 = 0.05;

impl Fault {
    /// Every fault, in the order of the summary table.
    pub const ALL: [Fault; 10] = [Fault::Baseline, Fault::KillPlanner, Fault::KillPerception, Fault::KillRecorder, Fault::KillController, Fault::StopController, Fault::KillDriver, Fault::Bus1, Fault::Bus10, Fault::NanInputs];

    /// The command-line name (`kill-planner`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Fault::Baseline => "baseline",
            Fault::KillPlanner => "kill-planner",
            Fault::KillPerception => "kill-perception",
            Fault::KillRecorder => "kill-recorder",
            Fault::KillController => "kill-controller",
            Fault::StopController => "stop-controller",
            Fault::KillDriver => "kill-driver",
            Fault::Bus1 => "bus-1",
            Fault::Bus10 => "bus-10",
            Fault::NanInputs => "nan-inputs",
        }
    }

    /// What the summary table says was done.
    pub fn description(self) -> &'static str {
        match self {
            Fault::Baseline => "nothing (the walk alone)",
            Fault::KillPlanner => "kill -9 the planner",
            Fault::KillPerception => "kill -9 the perception",
            Fault::KillRecorder => "kill -9 the recorder",
            Fault::KillController => "kill -9 the controller",
            Fault::StopController => "SIGSTOP the controller 50 ms",
            Fault::KillDriver => "kill -9 the motor-driver",
            Fault::Bus1 => "drop and corrupt 1 % of bus frames",
            Fault::Bus10 => "drop and corrupt 10 % of bus frames",
            Fault::NanInputs => "NaN and out-of-range samples on every input",
        }
    }

    /// The supervised process the fault hits by signal, if any: `planner` is the role's active
    /// member.
    pub fn target(self) -> Option<&'static str> {
        match self {
            Fault::KillPlanner => Some("planner"),
            Fault::KillPerception => Some("perception"),
            Fault::KillRecorder => Some("recorder"),
            Fault::KillController | Fault::StopController => Some("controller"),
            Fault::KillDriver => Some("motor-driver"),
            Fault::Baseline | Fault::Bus1 | Fault::Bus10 | Fault::NanInputs => None,
        }
    }

    /// The signal sent to [`Fault::target`].
    pub fn signal(self) -> Option<i32> {
        match self {
            Fault::StopController => Some(libc::SIGSTOP),
            _ => self.target().map(|_| libc::SIGKILL),
        }
    }

    /// The simulator's bus fault rates (`[bus_faults]`: drop, corrupt) for the run.
    pub fn bus_rates(self) -> Option<(f64, f64)> {
        match self {
            Fault::Bus1 => Some((0.01, 0.01)),
            Fault::Bus10 => Some((0.1, 0.1)),
            _ => None,
        }
    }

    /// After the fault the driver damps and the robot must be re-armed and stand again.
    pub fn needs_rearm(self) -> bool {
        matches!(self, Fault::KillController | Fault::StopController | Fault::KillDriver)
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn every_fault_is_listed_once_and_its_command_line_name_is_its_name() {
        for (i, f) in Fault::ALL.iter().enumerate() {
            assert!(!Fault::ALL[..i].contains(f), "{f} listed twice");
            assert_eq!(f.to_possible_value().unwrap().get_name(), f.name());
            assert_eq!(serde_json::to_value(f).unwrap(), serde_json::Value::String(f.name().into()));
        }
        assert_eq!(Fault::value_variants().len(), Fault::ALL.len());
    }

    #[test]
    fn a_signal_goes_with_a_target_and_bus_rates_with_none() {
        for f in Fault::ALL {
            assert_eq!(f.signal().is_some(), f.target().is_some(), "{f}");
            if f.bus_rates().is_some() {
                assert!(f.target().is_none(), "{f}");
            }
        }
    }
}
