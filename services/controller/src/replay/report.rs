//! What a replay found: ticks replayed and identical, per controller instance and in all, the
//! first difference and the largest of each command field.

use serde::Serialize;

use super::compare::{CommandComparison, CommandField, ValueDifference};

/// A difference located in the replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TickDifference {
    /// Index of the controller instance (segment) in the recording, from 0.
    pub segment: usize,
    /// Its writer id.
    pub writer_id: u64,
    /// The tick: the status's sequence number, from 1 in each instance.
    pub tick: u64,
    /// The stamp of the tick's joint-state sample, ns.
    pub joint_state_stamp_ns: u64,
    /// The bus joint name (`len` differences: empty).
    pub joint_name: String,
    /// The value that differs.
    #[serde(flatten)]
    pub value: ValueDifference,
    /// `|replayed - recorded|` (infinite for a NaN, then serialised as null).
    pub abs_difference: f64,
}

/// The largest difference of one command field over the replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldMaximum {
    /// The field.
    pub field: CommandField,
    /// Ticks on which the field differed.
    pub ticks_differing: u64,
    /// Where it was largest, `None` when the field never differed.
    pub largest: Option<TickDifference>,
}

/// The ticks of one controller instance.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SegmentReport {
    /// The instance's writer id.
    pub writer_id: u64,
    /// Ticks replayed.
    pub ticks_replayed: u64,
    /// Ticks whose command was identical bit for bit.
    pub ticks_identical: u64,
}

/// How many new samples the statuses named, that replay handed over.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct InputsFed {
    /// Operator-mode requests.
    pub modes: u64,
    /// Footstep plans.
    pub plans: u64,
    /// Planar-regions samples.
    pub regions: u64,
    /// Supervisor-health samples.
    pub health: u64,
}

/// The replay of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// Ticks replayed, every instance.
    pub ticks_replayed: u64,
    /// Ticks whose command was identical bit for bit.
    pub ticks_identical: u64,
    /// Ticks replayed whose command the recorded process could not publish (not compared).
    pub ticks_without_command: u64,
    /// Last ticks of a controller instance not replayed because the recording ends before
    /// their samples (command or input) were recorded.
    pub ticks_cut_at_end: u64,
    /// Per controller instance, in the order they started.
    pub segments: Vec<SegmentReport>,
    /// The first value that differed, `None` when every command was identical.
    pub first_difference: Option<TickDifference>,
    /// Per command field.
    pub max_abs_difference: Vec<FieldMaximum>,
    /// The inputs handed over besides joint states and IMU samples.
    pub inputs_fed: InputsFed,
    #[serde(skip)]
    joint_names: Vec<String>,
}

impl ReplayReport {
    /// An empty report; `joint_names` in bus order name the joints of differences.
    pub fn new(joint_names: Vec<String>) -> Self {
        Self {
            ticks_replayed: 0,
            ticks_identical: 0,
            ticks_without_command: 0,
            ticks_cut_at_end: 0,
            segments: Vec::new(),
            first_difference: None,
            max_abs_difference: CommandField::ALL.iter().map(|&field| FieldMaximum { field, ticks_differing: 0, largest: None }).collect(),
            inputs_fed: InputsFed::default(),
            joint_names,
        }
    }

    /// Whether every compared command was identical (and there was one).
    pub fn identical(&self) -> bool {
        self.ticks_replayed > 0 && self.ticks_identical + self.ticks_without_command == self.ticks_replayed
    }

    /// Starts the ticks of the controller instance `writer_id`.
    pub fn start_segment(&mut self, writer_id: u64) {
        self.segments.push(SegmentReport { writer_id, ticks_replayed: 0, ticks_identical: 0 });
    }

    /// Counts a replayed tick whose command was not recorded.
    pub fn no_command(&mut self) {
        self.ticks_replayed += 1;
        self.ticks_without_command += 1;
        if let Some(s) = self.segments.last_mut() {
            s.ticks_replayed += 1;
        }
    }

    /// Counts the last tick of an instance whose samples the recording lacks.
    pub fn cut_at_end(&mut self) {
        self.ticks_cut_at_end += 1;
    }

    /// Counts the new inputs of a tick.
    pub fn count_inputs(&mut self, mode: bool, plan: bool, regions: bool, health: bool) {
        let f = &mut self.inputs_fed;
        f.modes += u64::from(mode);
        f.plans += u64::from(plan);
        f.regions += u64::from(regions);
        f.health += u64::from(health);
    }

    /// Adds tick `tick` (joint state stamped `stamp_ns`) of the current segment, compared.
    pub fn add_tick(&mut self, tick: u64, stamp_ns: u64, c: &CommandComparison) {
        let segment = self.segments.len().saturating_sub(1);
        let writer_id = self.segments.last().map_or(0, |s| s.writer_id);
        self.ticks_replayed += 1;
        let identical = c.identical();
        self.ticks_identical += u64::from(identical);
        if let Some(s) = self.segments.last_mut() {
            s.ticks_replayed += 1;
            s.ticks_identical += u64::from(identical);
        }
        let locate = |value: ValueDifference| TickDifference {
            segment,
            writer_id,
            tick,
            joint_state_stamp_ns: stamp_ns,
            joint_name: if value.field == CommandField::Len { String::new() } else { self.joint_names.get(value.joint).cloned().unwrap_or_default() },
            abs_difference: value.abs(),
            value,
        };
        if self.first_difference.is_none() {
            self.first_difference = c.first.map(locate);
        }
        let located: Vec<Option<TickDifference>> = c.largest.iter().map(|d| d.map(locate)).collect();
        for (m, d) in self.max_abs_difference.iter_mut().zip(located) {
            let Some(d) = d else { continue };
            m.ticks_differing += 1;
            if m.largest.as_ref().is_none_or(|l| d.abs_difference > l.abs_difference) {
                m.largest = Some(d);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::compare::compare_commands;
    use shared_types::JointCommand;

    fn commands() -> (JointCommand, JointCommand) {
        let mut a: JointCommand = bytemuck::Zeroable::zeroed();
        a.len = 2;
        a.kp_nm_per_rad = [300.0; shared_types::MAX_JOINTS];
        (a, a)
    }

    #[test]
    fn the_report_keeps_the_first_differing_tick_and_the_largest_per_field() {
        let mut r = ReplayReport::new(vec!["fl_hip".into(), "fl_knee".into()]);
        r.start_segment(7);
        let (a, mut b) = commands();
        r.add_tick(1, 100, &compare_commands(&a, &b));
        b.kp_nm_per_rad[1] = 250.0;
        r.add_tick(2, 200, &compare_commands(&a, &b));
        b.kp_nm_per_rad[0] = 100.0;
        r.add_tick(3, 300, &compare_commands(&a, &b));
        assert_eq!((r.ticks_replayed, r.ticks_identical), (3, 1));
        assert!(!r.identical());
        let first = r.first_difference.clone().expect("a difference");
        assert_eq!((first.tick, first.joint_state_stamp_ns, first.joint_name.as_str(), first.abs_difference), (2, 200, "fl_knee", 50.0));
        let kp = &r.max_abs_difference[4];
        assert_eq!(kp.field, CommandField::KpNmPerRad);
        assert_eq!(kp.ticks_differing, 2);
        let largest = kp.largest.as_ref().expect("kp differed");
        assert_eq!((largest.tick, largest.joint_name.as_str(), largest.abs_difference), (3, "fl_hip", 200.0));
        assert!(r.max_abs_difference[1].largest.is_none());
        assert_eq!(r.segments, vec![SegmentReport { writer_id: 7, ticks_replayed: 3, ticks_identical: 1 }]);
    }

    #[test]
    fn identical_needs_a_tick_and_every_compared_command_equal() {
        let mut r = ReplayReport::new(Vec::new());
        assert!(!r.identical(), "nothing replayed is not a pass");
        r.start_segment(1);
        let (a, b) = commands();
        r.add_tick(1, 0, &compare_commands(&a, &b));
        r.no_command();
        assert!(r.identical());
        assert_eq!((r.ticks_replayed, r.ticks_identical, r.ticks_without_command), (2, 1, 1));
        let json = serde_json::to_value(&r).expect("the report serialises");
        assert_eq!(json["ticks_identical"], 1);
        assert!(json["first_difference"].is_null());
        assert_eq!(json["max_abs_difference"][4]["field"], "kp_nm_per_rad");
        assert!(json.get("joint_names").is_none());
    }
}
