//! The solver outcome of a QP tick.

/// Solver outcome, clarabel's status in Cairn's terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QpStatus {
    /// No solve has run yet.
    #[default]
    Unsolved,
    /// Solved to the configured tolerance.
    Solved,
    /// Solved to clarabel's reduced tolerances: usable.
    AlmostSolved,
    /// The constraints cannot all hold (e.g. the limits forbid carrying the weight).
    PrimalInfeasible,
    /// The cost is unbounded below (cannot happen with positive regularisation weights).
    DualInfeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// Anything else clarabel reports (time limit, numerical error, insufficient progress).
    NumericalTrouble,
}

impl QpStatus {
    /// True when the solution may be used.
    pub fn is_usable(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }
}
