//! A dense solver for the box-and-equality QP
//!
//! ```text
//! minimise 0.5 x^T P x + q^T x   subject to   A x = b,   lower <= x <= upper
//! ```
//!
//! with `P` symmetric positive definite: the whole-body QP of [`crate::inverse_dynamics_qp`] in
//! its full-acceleration formulation (n <= 34 and 18 equality rows on LLAMA). Owns the
//! active-set iteration and its linear algebra on preallocated buffers; it knows nothing of the
//! robot (the caller keeps the working set between ticks and maps it to the next problem's
//! variables).
//!
//! # Method
//!
//! Primal-dual active set on the bounds (Hintermüller, Ito and Kunisch, "The primal-dual active
//! set strategy as a semismooth Newton method", SIAM J. Optim. 13(3), 2003). With one multiplier
//! `z` per variable (`z > 0` pushes against the upper bound, `z < 0` against the lower), the KKT
//! conditions are `P x + q + A^T y + z = 0`, `A x = b`, and per variable either `z = 0` and
//! `lower <= x <= upper` (free), or `x = upper` and `z >= 0`, or `x = lower` and `z <= 0`. Each
//! iteration fixes the working-set variables at their bounds and solves the equality-constrained
//! QP in the free ones, `F`: Cholesky `P_FF = L L^T`, then the Schur complement
//! `S = A_F P_FF^-1 A_F^T = W^T W` (`W = L^-1 A_F^T`) for `y`, then `x_F` and the multipliers of
//! the fixed variables. The next working set follows from the primal violations of the free
//! variables and the signs of the fixed ones' multipliers (the rule `z + c (x - bound)` of the
//! paper, with `c_i = P_ii` so that `z_i / c_i` is in the units of `x_i` and the rule does not
//! depend on how each variable is scaled). A variable leaves its bound only when its multiplier
//! has the wrong sign by more than the tolerance, and enters one only when it is past it by more
//! than the tolerance, so rounding at a weakly active bound cannot flip it back and forth.
//!
//! Two departures from the paper's iteration, both for convergence, which it proves for
//! M-matrices only (the whole-body QP's `P` is not one: its force basis vectors overlap):
//! - **Half the largest.** Of the changes the rule asks for, an iteration makes those whose
//!   violation (distance past the bound, or wrong-sign multiplier over `P_ii`) is at least half
//!   the largest; the others wait for the next solve, which often makes them unnecessary.
//! - **One at a time after a repeat.** When a working set comes back after others, the
//!   iteration makes one change per solve from there on, the largest; a working set met again
//!   in that mode is reported as cycling.
//!
//! Measured with a prototype of this method: on 300 random dense problems with many active
//! bounds (the unit test's kind) the paper's iteration cycles on 145, this one fails on 7; on
//! the 4 000 QPs of a recorded trot, started cold, the paper's cycles on 12, this one on 1, and
//! takes at most 16 iterations (making every change until the switch: up to 53).
//!
//! A working set that fixes so many variables that the equality rows lose their rank on the
//! free ones (a cold start overshoots so; so can a warm start from another problem) is not
//! solved: the variables it newly fixed are freed again, relative to the last working set that
//! could be solved (all free before the first), which keeps the rank.
//!
//! The iteration stops when the working set repeats at once: the last solve then satisfies the
//! KKT conditions (to the tolerance for the bounds and multiplier signs, to rounding for the
//! rest, which is checked and returned as [`KktResiduals`]). Cycling, the iteration cap, a
//! factorisation that fails (`P_FF` or `S` not positive definite: more equalities than free
//! variables, or dependent ones) and inputs that are not finite or have an empty box are
//! errors, on which the caller falls back to an interior-point solver. The working set of a
//! solve is the warm start of the next, so a slowly changing problem takes one or two
//! iterations.
//!
//! No allocation after [`DenseQp::new`], no panics on any input (dimensions are checked first).
//!
//! [`RecordedQp`] is an owned problem (a copy of a tick's whole-body QP with the working set
//! the tick started from, or one built by hand) for tests and benches.

mod problem;

use nalgebra::DMatrixView;

pub use self::problem::{RecordedQp, RecordedQpSolution};

/// A variable's place in the working set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BoundState {
    /// Between its bounds, its multiplier zero.
    #[default]
    Free,
    /// Held at its lower bound (multiplier `z <= 0`).
    Lower,
    /// Held at its upper bound (multiplier `z >= 0`).
    Upper,
}

/// One problem, borrowed: `n` variables, `m` equality rows.
#[derive(Debug, Clone, Copy)]
pub struct DenseQpProblem<'a> {
    /// `P`, n x n, symmetric positive definite (both triangles are read).
    pub p: DMatrixView<'a, f64>,
    /// `q`, n.
    pub q: &'a [f64],
    /// `A`, m x n.
    pub a: DMatrixView<'a, f64>,
    /// `b`, m.
    pub b: &'a [f64],
    /// Lower bounds, n, finite.
    pub lower: &'a [f64],
    /// Upper bounds, n, finite, at least the lower ones.
    pub upper: &'a [f64],
}

/// Iteration limit and tolerance of [`DenseQp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseQpSettings {
    /// Most subproblem solves per call; more is [`DenseQpSolveError::MaxIterations`].
    pub max_iterations: u32,
    /// Relative tolerance: a bound may be exceeded, or a multiplier have the wrong sign, by
    /// `tolerance * (1 + max(|lower_i|, |upper_i|))` in the units of `x_i` (the multiplier
    /// divided by `P_ii`); the stationarity and equality residuals must be below `tolerance`
    /// relative to the largest term of their sums.
    pub tolerance: f64,
}

/// KKT residuals of a solution, absolute (infinity norms).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KktResiduals {
    /// `max |P x + q + A^T y + z|`.
    pub stationarity: f64,
    /// `max |A x - b|`.
    pub equality: f64,
    /// Largest bound violation, in the units of `x`.
    pub bound: f64,
    /// Largest multiplier of the wrong sign (`z_i < 0` at an upper bound, `z_i > 0` at a lower).
    pub multiplier_sign: f64,
}

/// What a successful [`DenseQp::solve`] reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseQpReport {
    /// Subproblem solves, the last one included (1 when the warm start was the solution's
    /// working set).
    pub iterations: u32,
    /// Of those, the ones after the switch to one change at a time (0: no working set came
    /// back).
    pub one_at_a_time: u32,
    /// KKT residuals of the solution.
    pub residuals: KktResiduals,
}

/// Why [`DenseQp::solve`] returned no solution (the caller then falls back to another solver).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DenseQpSolveError {
    /// A problem dimension does not fit the others or the solver's capacity.
    #[error("dense QP: `{argument}` has {got} entries, expected {expected}")]
    WrongDimensions {
        /// Argument name.
        argument: &'static str,
        /// What fits.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// An input holds a NaN or an infinity.
    #[error("dense QP: `{argument}` is not finite")]
    NotFinite {
        /// Argument name.
        argument: &'static str,
    },
    /// A variable's lower bound is above its upper bound.
    #[error("dense QP: variable {variable} has a lower bound above its upper bound")]
    EmptyBox {
        /// Variable index.
        variable: usize,
    },
    /// `P` restricted to the free variables is not (numerically) positive definite.
    #[error("dense QP: P on the free variables is not positive definite (iteration {iteration})")]
    NotPositiveDefinite {
        /// Iteration at which the factorisation failed; 0 when a diagonal entry of `P` is not
        /// positive (seen before iterating).
        iteration: u32,
    },
    /// The equality rows restricted to the free variables are dependent (or outnumber them).
    #[error("dense QP: the equality rows on the free variables are rank deficient (iteration {iteration})")]
    RankDeficientEqualities {
        /// Iteration at which the factorisation failed.
        iteration: u32,
    },
    /// A working set came back after others: the iteration would cycle.
    #[error("dense QP: the working set cycles (after {iterations} iterations)")]
    Cycling {
        /// Iterations run.
        iterations: u32,
    },
    /// The iteration limit was reached.
    #[error("dense QP: no fixed working set within {iterations} iterations")]
    MaxIterations {
        /// Iterations run.
        iterations: u32,
    },
    /// The working set is fixed but the KKT residuals exceed the tolerance (ill-conditioning).
    #[error("dense QP: KKT residuals over tolerance: {residuals:?}")]
    Inaccurate {
        /// The residuals reached.
        residuals: KktResiduals,
    },
}

/// Share of the largest violation a variable's must reach for its working-set change to be made
/// in the same iteration (module docs).
const BLOCK_FRACTION: f64 = 0.5;

/// Smallest Cholesky pivot accepted, relative to the diagonal entry it came from: below it the
/// column is numerically dependent on the earlier ones.
const PIVOT_RELATIVE: f64 = 1e-13;

/// The solver: buffers for up to `n_max` variables and `m_max` equality rows.
#[derive(Debug, Clone)]
pub struct DenseQp {
    settings: DenseQpSettings,
    n_max: usize,
    m_max: usize,
    /// Working set of the current iteration, then of the solution.
    set: Vec<BoundState>,
    next: Vec<BoundState>,
    /// The last working set whose subproblem could be solved (all free before the first).
    solved: Vec<BoundState>,
    /// Every working set solved in this call, `n_max` per iteration, for the cycling guard.
    history: Vec<BoundState>,
    /// Indices of the free variables.
    free: Vec<usize>,
    /// `L` of `P_FF`, column-major with leading dimension `n_max`.
    l: Vec<f64>,
    /// `W = L^-1 A_F^T`, one column of `n_max` per equality row.
    w: Vec<f64>,
    /// Cholesky factor of `S = W^T W`, leading dimension `m_max`.
    s: Vec<f64>,
    /// Diagonal of the matrix being factored (the pivot reference).
    diagonal: Vec<f64>,
    /// Free-variable workspace: `q_F + P_FA x_A`, then `L^-1` of it, then `x_F`.
    r: Vec<f64>,
    /// Equality workspace: right-hand side for `y`.
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// Dimensions of the last problem.
    n: usize,
    m: usize,
    /// Subproblems solved by the last call.
    iterations: u32,
}

impl DenseQp {
    /// A solver for problems of up to `n_max` variables and `m_max` equality rows. The only
    /// allocating call.
    pub fn new(n_max: usize, m_max: usize, settings: DenseQpSettings) -> Self {
        let iterations = settings.max_iterations as usize;
        Self {
            settings,
            n_max,
            m_max,
            set: vec![BoundState::Free; n_max],
            next: vec![BoundState::Free; n_max],
            solved: vec![BoundState::Free; n_max],
            history: vec![BoundState::Free; n_max * iterations],
            free: vec![0; n_max],
            l: vec![0.0; n_max * n_max],
            w: vec![0.0; n_max * m_max],
            s: vec![0.0; m_max * m_max],
            diagonal: vec![0.0; n_max.max(m_max)],
            r: vec![0.0; n_max],
            t: vec![0.0; m_max],
            x: vec![0.0; n_max],
            y: vec![0.0; m_max],
            z: vec![0.0; n_max],
            n: 0,
            m: 0,
            iterations: 0,
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &DenseQpSettings {
        &self.settings
    }

    /// Solves `problem` starting from the working set `initial` (n entries; all
    /// [`BoundState::Free`] for a cold start). On success the solution is in [`Self::x`],
    /// [`Self::y`], [`Self::z`] and its working set in [`Self::working_set`]; on error those
    /// hold the last iterate and must not be used.
    pub fn solve(&mut self, problem: &DenseQpProblem, initial: &[BoundState]) -> Result<DenseQpReport, DenseQpSolveError> {
        self.iterations = 0;
        let (n, m) = self.check(problem, initial)?;
        self.n = n;
        self.m = m;
        self.set[..n].copy_from_slice(initial);
        let iterations = self.settings.max_iterations;
        let tolerance = self.settings.tolerance;
        // The all-free set is solvable whenever A has full row rank (P is positive definite).
        self.solved[..n].fill(BoundState::Free);
        // One change per iteration once the block changes cycled; history compared from `since`.
        let (mut single, mut since) = (false, 0);
        for iteration in 1..=iterations {
            self.iterations = iteration;
            let it = iteration as usize - 1;
            self.history[it * self.n_max..it * self.n_max + n].copy_from_slice(&self.set[..n]);
            match self.solve_subproblem(problem, n, m, iteration) {
                Err(DenseQpSolveError::RankDeficientEqualities { .. }) if self.release_new_bounds(n) => continue,
                result => result?,
            }
            self.solved[..n].copy_from_slice(&self.set[..n]);
            self.update_working_set(problem, n, tolerance);
            if self.next[..n] == self.set[..n] {
                let residuals = self.residuals(problem, n, m);
                return if self.accurate(problem, n, m, &residuals) {
                    Ok(DenseQpReport { iterations: iteration, one_at_a_time: if single { iteration - since as u32 } else { 0 }, residuals })
                } else {
                    Err(DenseQpSolveError::Inaccurate { residuals })
                };
            }
            self.limit_changes(problem, n, single);
            let seen = (since..it).any(|k| self.history[k * self.n_max..k * self.n_max + n] == self.next[..n]);
            if seen && single {
                return Err(DenseQpSolveError::Cycling { iterations: iteration });
            }
            if seen {
                (single, since) = (true, it);
                self.update_working_set(problem, n, tolerance);
                self.limit_changes(problem, n, true);
            }
            let (set, next) = (&mut self.set, &self.next);
            set[..n].copy_from_slice(&next[..n]);
        }
        Err(DenseQpSolveError::MaxIterations { iterations })
    }

    /// Subproblems solved by the last call, whether it succeeded or not.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// The primal solution of the last solve, n.
    pub fn x(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// The equality multipliers of the last solve, m (`P x + q + A^T y + z = 0`).
    pub fn y(&self) -> &[f64] {
        &self.y[..self.m]
    }

    /// The bound multipliers of the last solve, n (positive at upper bounds, negative at lower).
    pub fn z(&self) -> &[f64] {
        &self.z[..self.n]
    }

    /// The working set of the last solve, n: the warm start of the next.
    pub fn working_set(&self) -> &[BoundState] {
        &self.set[..self.n]
    }

    fn check(&self, p: &DenseQpProblem, initial: &[BoundState]) -> Result<(usize, usize), DenseQpSolveError> {
        let n = p.q.len();
        let m = p.b.len();
        let dims = [
            ("q", self.n_max.min(n), n),
            ("b", self.m_max.min(m), m),
            ("P rows", n, p.p.nrows()),
            ("P columns", n, p.p.ncols()),
            ("A rows", m, p.a.nrows()),
            ("A columns", n, p.a.ncols()),
            ("lower", n, p.lower.len()),
            ("upper", n, p.upper.len()),
            ("initial working set", n, initial.len()),
        ];
        for (argument, expected, got) in dims {
            if expected != got {
                return Err(DenseQpSolveError::WrongDimensions { argument, expected, got });
            }
        }
        let finite = |mut it: std::slice::Iter<f64>| it.all(|v| v.is_finite());
        let finite_view = |v: &DMatrixView<f64>| v.iter().all(|x| x.is_finite());
        let checks = [
            ("P", finite_view(&p.p)),
            ("q", finite(p.q.iter())),
            ("A", finite_view(&p.a)),
            ("b", finite(p.b.iter())),
            ("lower", finite(p.lower.iter())),
            ("upper", finite(p.upper.iter())),
        ];
        if let Some((argument, _)) = checks.iter().find(|(_, ok)| !ok) {
            return Err(DenseQpSolveError::NotFinite { argument });
        }
        if let Some(variable) = (0..n).find(|&i| p.lower[i] > p.upper[i]) {
            return Err(DenseQpSolveError::EmptyBox { variable });
        }
        // The working-set rule divides by P_ii, also for variables no factorisation sees.
        if (0..n).any(|i| p.p[(i, i)] <= 0.0) {
            return Err(DenseQpSolveError::NotPositiveDefinite { iteration: 0 });
        }
        Ok((n, m))
    }

    /// Fixes the working-set variables at their bounds and solves for the free ones, `y` and the
    /// fixed ones' multipliers.
    fn solve_subproblem(&mut self, p: &DenseQpProblem, n: usize, m: usize, iteration: u32) -> Result<(), DenseQpSolveError> {
        let ld = self.n_max;
        let mut nf = 0;
        for i in 0..n {
            match self.set[i] {
                BoundState::Free => {
                    self.free[nf] = i;
                    nf += 1;
                }
                BoundState::Lower => self.x[i] = p.lower[i],
                BoundState::Upper => self.x[i] = p.upper[i],
            }
        }
        if m > nf {
            return Err(DenseQpSolveError::RankDeficientEqualities { iteration });
        }
        let free = &self.free[..nf];
        // r = q_F + P_FA x_A; L L^T = P_FF.
        for (k, &i) in free.iter().enumerate() {
            let mut s = p.q[i];
            for j in 0..n {
                if self.set[j] != BoundState::Free {
                    s += p.p[(i, j)] * self.x[j];
                }
            }
            self.r[k] = s;
        }
        for (c, &j) in free.iter().enumerate() {
            for (r, &i) in free.iter().enumerate().skip(c) {
                self.l[r + c * ld] = p.p[(i, j)];
            }
        }
        if !cholesky_in_place(&mut self.l, nf, ld, &mut self.diagonal) {
            return Err(DenseQpSolveError::NotPositiveDefinite { iteration });
        }
        forward_substitute(&self.l, nf, ld, &mut self.r[..nf]);
        if m > 0 {
            self.solve_equality_multipliers(p, n, m, nf, iteration)?;
        }
        // x_F = -L^-T (L^-1 r + W y).
        backward_substitute(&self.l, nf, ld, &mut self.r[..nf]);
        for (k, &i) in self.free[..nf].iter().enumerate() {
            self.x[i] = -self.r[k];
        }
        // z = -(P x + q + A^T y) on the fixed variables, zero on the free ones.
        for i in 0..n {
            self.z[i] = if self.set[i] == BoundState::Free { 0.0 } else { -self.gradient(p, i, m) };
        }
        Ok(())
    }

    /// With `L` and `L^-1 r` of the `nf` free variables: the equality multipliers `y` from the
    /// Schur complement, and `r` advanced to `L^-1 r + W y`.
    fn solve_equality_multipliers(&mut self, p: &DenseQpProblem, n: usize, m: usize, nf: usize, iteration: u32) -> Result<(), DenseQpSolveError> {
        let ld = self.n_max;
        let free = &self.free[..nf];
        // W = L^-1 A_F^T; t = (b - A_A x_A) + W^T (L^-1 r).
        for e in 0..m {
            let col = &mut self.w[e * ld..e * ld + nf];
            for (k, &i) in free.iter().enumerate() {
                col[k] = p.a[(e, i)];
            }
            forward_substitute(&self.l, nf, ld, col);
            let mut t = p.b[e];
            for j in 0..n {
                if self.set[j] != BoundState::Free {
                    t -= p.a[(e, j)] * self.x[j];
                }
            }
            self.t[e] = t + dot(col, &self.r[..nf]);
        }
        // S = W^T W (lower triangle), S y = -t.
        let ls = self.m_max;
        for c in 0..m {
            for r in c..m {
                self.s[r + c * ls] = dot(&self.w[r * ld..r * ld + nf], &self.w[c * ld..c * ld + nf]);
            }
        }
        if !cholesky_in_place(&mut self.s, m, ls, &mut self.diagonal) {
            return Err(DenseQpSolveError::RankDeficientEqualities { iteration });
        }
        for e in 0..m {
            self.y[e] = -self.t[e];
        }
        forward_substitute(&self.s, m, ls, &mut self.y[..m]);
        backward_substitute(&self.s, m, ls, &mut self.y[..m]);
        // L^-1 r + W y.
        for e in 0..m {
            let ye = self.y[e];
            for (rk, wk) in self.r[..nf].iter_mut().zip(&self.w[e * ld..e * ld + nf]) {
                *rk += wk * ye;
            }
        }
        Ok(())
    }

    /// After a working set left too few free variables for the equalities: frees again the
    /// variables it fixed that were free in the last solved set (the free set then contains
    /// that set's, so the equality rows keep their rank). False when there were none.
    fn release_new_bounds(&mut self, n: usize) -> bool {
        let mut released = false;
        for (s, solved) in self.set[..n].iter_mut().zip(&self.solved[..n]) {
            if *solved == BoundState::Free && *s != BoundState::Free {
                *s = BoundState::Free;
                released = true;
            }
        }
        released
    }

    /// How far variable `i` violates its conditions, in the units of x: past its bound when
    /// free, its multiplier's wrong sign over `P_ii` when fixed.
    fn violation(&self, p: &DenseQpProblem, i: usize) -> f64 {
        let zc = self.z[i] / p.p[(i, i)];
        match self.set[i] {
            BoundState::Free => (self.x[i] - p.upper[i]).max(p.lower[i] - self.x[i]),
            BoundState::Upper => -zc,
            BoundState::Lower => zc,
        }
    }

    /// Of the changes from `set` to `next`, keeps those whose violation is at least
    /// [`BLOCK_FRACTION`] of the largest; with `single` only the largest, and that one towards
    /// free when the variable is fixed.
    fn limit_changes(&mut self, p: &DenseQpProblem, n: usize, single: bool) {
        let mut largest: Option<(usize, f64)> = None;
        for i in (0..n).filter(|&i| self.next[i] != self.set[i]) {
            let v = self.violation(p, i);
            if largest.is_none_or(|(_, l)| v > l) {
                largest = Some((i, v));
            }
        }
        let Some((k, most)) = largest else { return };
        if single {
            let to = if self.set[k] == BoundState::Free { self.next[k] } else { BoundState::Free };
            let (next, set) = (&mut self.next, &self.set);
            next[..n].copy_from_slice(&set[..n]);
            next[k] = to;
            return;
        }
        for i in 0..n {
            if self.next[i] != self.set[i] && self.violation(p, i) < BLOCK_FRACTION * most {
                self.next[i] = self.set[i];
            }
        }
    }

    /// Row `i` of `P x + q + A^T y`.
    fn gradient(&self, p: &DenseQpProblem, i: usize, m: usize) -> f64 {
        let mut g = p.q[i];
        for j in 0..p.q.len() {
            g += p.p[(i, j)] * self.x[j];
        }
        for e in 0..m {
            g += p.a[(e, i)] * self.y[e];
        }
        g
    }

    /// The next working set from the current iterate (module docs: the rule of the paper with
    /// `c_i = P_ii` and a tolerance against flipping at weakly active bounds).
    fn update_working_set(&mut self, p: &DenseQpProblem, n: usize, tolerance: f64) {
        for i in 0..n {
            let (lo, hi, x) = (p.lower[i], p.upper[i], self.x[i]);
            let tol = tolerance * (1.0 + lo.abs().max(hi.abs()));
            // z / c in the units of x (c = P_ii > 0 when P is positive definite).
            let zc = self.z[i] / p.p[(i, i)];
            self.next[i] = match self.set[i] {
                BoundState::Free if x > hi + tol => BoundState::Upper,
                BoundState::Free if x < lo - tol => BoundState::Lower,
                BoundState::Free => BoundState::Free,
                BoundState::Upper if zc >= -tol => BoundState::Upper,
                BoundState::Upper if zc < -(hi - lo) => BoundState::Lower,
                BoundState::Lower if zc <= tol => BoundState::Lower,
                BoundState::Lower if zc > hi - lo => BoundState::Upper,
                BoundState::Upper | BoundState::Lower => BoundState::Free,
            };
        }
    }

    fn residuals(&self, p: &DenseQpProblem, n: usize, m: usize) -> KktResiduals {
        let mut r = KktResiduals::default();
        for i in 0..n {
            r.stationarity = r.stationarity.max((self.gradient(p, i, m) + self.z[i]).abs());
            r.bound = r.bound.max(p.lower[i] - self.x[i]).max(self.x[i] - p.upper[i]);
            let wrong_sign = match self.set[i] {
                BoundState::Free => self.z[i].abs(),
                BoundState::Upper => -self.z[i],
                BoundState::Lower => self.z[i],
            };
            r.multiplier_sign = r.multiplier_sign.max(wrong_sign);
        }
        for e in 0..m {
            let ax = (0..n).map(|j| p.a[(e, j)] * self.x[j]).sum::<f64>();
            r.equality = r.equality.max((ax - p.b[e]).abs());
        }
        r
    }

    /// Stationarity and equality residuals within the tolerance relative to the largest term
    /// of their sums (bounds and signs hold to the tolerance by the working-set rule).
    fn accurate(&self, p: &DenseQpProblem, n: usize, m: usize, r: &KktResiduals) -> bool {
        let tol = self.settings.tolerance;
        let mut gradient_scale = 1.0f64;
        for i in 0..n {
            gradient_scale = gradient_scale.max(p.q[i].abs()).max(self.z[i].abs());
            for j in 0..n {
                gradient_scale = gradient_scale.max((p.p[(i, j)] * self.x[j]).abs());
            }
            for e in 0..m {
                gradient_scale = gradient_scale.max((p.a[(e, i)] * self.y[e]).abs());
            }
        }
        let mut equality_scale = 1.0f64;
        for e in 0..m {
            equality_scale = equality_scale.max(p.b[e].abs());
            for j in 0..n {
                equality_scale = equality_scale.max((p.a[(e, j)] * self.x[j]).abs());
            }
        }
        r.stationarity <= tol * gradient_scale && r.equality <= tol * equality_scale
    }
}

/// Cholesky `A = L L^T` of the leading k x k block of `a` (column-major, leading dimension
/// `ld`), in place: reads the lower triangle, writes `L` there. False when a pivot is not above
/// [`PIVOT_RELATIVE`] times its diagonal entry (or the entry is not positive). `diagonal` is
/// scratch of at least k.
fn cholesky_in_place(a: &mut [f64], k: usize, ld: usize, diagonal: &mut [f64]) -> bool {
    for j in 0..k {
        diagonal[j] = a[j + j * ld];
    }
    for j in 0..k {
        let d = a[j + j * ld];
        if !(diagonal[j] > 0.0 && d > PIVOT_RELATIVE * diagonal[j]) {
            return false;
        }
        let ljj = d.sqrt();
        a[j + j * ld] = ljj;
        for i in j + 1..k {
            a[i + j * ld] /= ljj;
        }
        // Right-looking update of the trailing block, lower triangle, column by column.
        for c in j + 1..k {
            let lcj = a[c + j * ld];
            if lcj == 0.0 {
                continue;
            }
            let (head, tail) = a.split_at_mut(c * ld);
            let col_j = &head[j * ld + c..j * ld + k];
            for (acr, ljr) in tail[c..k].iter_mut().zip(col_j) {
                *acr -= ljr * lcj;
            }
        }
    }
    true
}

/// `v <- L^-1 v` for the k x k lower factor `l` (leading dimension `ld`).
fn forward_substitute(l: &[f64], k: usize, ld: usize, v: &mut [f64]) {
    for j in 0..k {
        let vj = v[j] / l[j + j * ld];
        v[j] = vj;
        for (vi, lij) in v[j + 1..k].iter_mut().zip(&l[j * ld + j + 1..j * ld + k]) {
            *vi -= lij * vj;
        }
    }
}

/// `v <- L^-T v` for the k x k lower factor `l` (leading dimension `ld`).
fn backward_substitute(l: &[f64], k: usize, ld: usize, v: &mut [f64]) {
    for j in (0..k).rev() {
        let s = dot(&l[j * ld + j + 1..j * ld + k], &v[j + 1..k]);
        v[j] = (v[j] - s) / l[j + j * ld];
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETTINGS: DenseQpSettings = DenseQpSettings { max_iterations: 100, tolerance: 1e-9 };

    fn cold(qp: &RecordedQp) -> Result<(Vec<f64>, DenseQp, DenseQpReport), DenseQpSolveError> {
        let mut solver = DenseQp::new(qp.n(), qp.n_eq(), SETTINGS);
        let report = solver.solve(&qp.problem(), &qp.warm_start)?;
        Ok((solver.x().to_vec(), solver, report))
    }

    #[test]
    fn a_box_only_problem_with_diagonal_p_is_the_clipped_unconstrained_minimum() {
        // x = clip(-q / P_ii): 2 is inside [-1, 3], -5 below -1, 8 above 3.
        let p = RecordedQp::from_rows(&[&[1.0, 0.0, 0.0], &[0.0, 2.0, 0.0], &[0.0, 0.0, 0.5]], &[-2.0, 10.0, -4.0], &[], &[], &[-1.0; 3], &[3.0; 3]);
        let (x, solver, report) = cold(&p).unwrap();
        assert_eq!(x, vec![2.0, -1.0, 3.0]);
        assert_eq!(solver.working_set(), &[BoundState::Free, BoundState::Lower, BoundState::Upper]);
        // Multipliers: -(P x + q) at the bounds: -(2 * -1 + 10) = -8, -(0.5 * 3 - 4) = 2.5.
        assert_eq!(solver.z(), &[0.0, -8.0, 2.5]);
        assert_eq!(report.iterations, 2, "one solve to find the violations, one to confirm");
    }

    #[test]
    fn an_equality_with_one_bound_active_matches_the_hand_solution() {
        // min 0.5 |x|^2 - x1 - x2, x1 + x2 = 1, 0 <= x1 <= 0.3, 0 <= x2 <= 2. Without the bound
        // x = (0.5, 0.5); with it x1 = 0.3, x2 = 0.7, y = 1 - 0.7 = 0.3 and
        // z1 = -(0.3 - 1 + 0.3) = 0.4 > 0 at the upper bound.
        let p = RecordedQp::from_rows(&[&[1.0, 0.0], &[0.0, 1.0]], &[-1.0, -1.0], &[&[1.0, 1.0]], &[1.0], &[0.0, 0.0], &[0.3, 2.0]);
        let (x, solver, report) = cold(&p).unwrap();
        assert!((x[0] - 0.3).abs() < 1e-15 && (x[1] - 0.7).abs() < 1e-15, "{x:?}");
        assert!((solver.y()[0] - 0.3).abs() < 1e-15, "{:?}", solver.y());
        assert!((solver.z()[0] - 0.4).abs() < 1e-15 && solver.z()[1] == 0.0, "{:?}", solver.z());
        assert!(report.residuals.stationarity < 1e-15 && report.residuals.equality < 1e-15, "{report:?}");
        // Warm-started from its own working set the solve confirms it in one iteration.
        let set = solver.working_set().to_vec();
        let mut again = DenseQp::new(2, 1, SETTINGS);
        assert_eq!(again.solve(&p.problem(), &set).unwrap().iterations, 1);
    }

    #[test]
    fn a_wrong_warm_start_is_left_for_the_right_working_set() {
        // Box only, all three started at their upper bound 3; the optimum (2, -1, 3) has x1
        // free and x2 at the other bound. At (3, 3, 3) the multipliers over P_ii are -1 and -8
        // (wrong sign), 2.5 (right): x2 jumps to its lower bound (-8 is below -(hi - lo) = -4),
        // and x1's change, under half the largest, waits a solve; the third solve confirms.
        let p = RecordedQp::from_rows(&[&[1.0, 0.0, 0.0], &[0.0, 2.0, 0.0], &[0.0, 0.0, 0.5]], &[-2.0, 10.0, -4.0], &[], &[], &[-1.0; 3], &[3.0; 3]);
        let mut solver = DenseQp::new(3, 0, SETTINGS);
        let report = solver.solve(&p.problem(), &[BoundState::Upper, BoundState::Upper, BoundState::Upper]).unwrap();
        assert_eq!(solver.x(), &[2.0, -1.0, 3.0]);
        assert_eq!(report.iterations, 3, "{report:?}");
        // With the equality row, fixing both variables leaves it no free variable: they are
        // freed again and the hand solution follows.
        let p = RecordedQp::from_rows(&[&[1.0, 0.0], &[0.0, 1.0]], &[-1.0, -1.0], &[&[1.0, 1.0]], &[1.0], &[0.0, 0.0], &[0.3, 2.0]);
        let mut solver = DenseQp::new(2, 1, SETTINGS);
        solver.solve(&p.problem(), &[BoundState::Lower, BoundState::Upper]).unwrap();
        assert!((solver.x()[0] - 0.3).abs() < 1e-15 && (solver.x()[1] - 0.7).abs() < 1e-15, "{:?}", solver.x());
    }

    #[test]
    fn the_iteration_cap_is_an_error() {
        let p = RecordedQp::from_rows(&[&[1.0, 0.0], &[0.0, 1.0]], &[-1.0, -1.0], &[&[1.0, 1.0]], &[1.0], &[0.0, 0.0], &[0.3, 2.0]);
        let mut solver = DenseQp::new(2, 1, DenseQpSettings { max_iterations: 1, ..SETTINGS });
        assert_eq!(solver.solve(&p.problem(), &p.warm_start), Err(DenseQpSolveError::MaxIterations { iterations: 1 }));
    }

    #[test]
    fn infeasible_and_degenerate_problems_are_errors() {
        let eye = [&[1.0, 0.0][..], &[0.0, 1.0][..]];
        // x1 + x2 = 5 in the unit box: no point. Both variables go to their upper bounds, which
        // leaves the row no free variable; freed again, they go back. One at a time, the same:
        // the cycling guard stops it.
        let infeasible = RecordedQp::from_rows(&eye, &[0.0, 0.0], &[&[1.0, 1.0]], &[5.0], &[0.0, 0.0], &[1.0, 1.0]);
        assert!(matches!(cold(&infeasible).map(|_| ()), Err(DenseQpSolveError::Cycling { .. })));
        // The same row twice: dependent equalities.
        let dependent = RecordedQp::from_rows(&eye, &[0.0, 0.0], &[&[1.0, 1.0], &[1.0, 1.0]], &[1.0, 1.0], &[-9.0, -9.0], &[9.0, 9.0]);
        assert_eq!(cold(&dependent).map(|_| ()), Err(DenseQpSolveError::RankDeficientEqualities { iteration: 1 }));
        // More equalities than variables (consistent ones, still refused).
        let over = RecordedQp::from_rows(&eye, &[0.0, 0.0], &[&[1.0, 0.0], &[0.0, 1.0], &[1.0, 1.0]], &[0.5, 0.5, 1.0], &[-9.0, -9.0], &[9.0, 9.0]);
        assert_eq!(cold(&over).map(|_| ()), Err(DenseQpSolveError::RankDeficientEqualities { iteration: 1 }));
        // Indefinite P, and a zero on its diagonal.
        let indefinite = RecordedQp::from_rows(&[&[1.0, 2.0], &[2.0, 1.0]], &[0.0, 0.0], &[], &[], &[-1.0, -1.0], &[1.0, 1.0]);
        assert_eq!(cold(&indefinite).map(|_| ()), Err(DenseQpSolveError::NotPositiveDefinite { iteration: 1 }));
        let semidefinite = RecordedQp::from_rows(&[&[1.0, 0.0], &[0.0, 0.0]], &[0.0, 0.0], &[], &[], &[-1.0, -1.0], &[1.0, 1.0]);
        assert_eq!(cold(&semidefinite).map(|_| ()), Err(DenseQpSolveError::NotPositiveDefinite { iteration: 0 }));
        // An empty box, a NaN, wrong dimensions, more variables than the solver was built for.
        let empty = RecordedQp::from_rows(&eye, &[0.0, 0.0], &[], &[], &[0.0, 2.0], &[1.0, 1.0]);
        assert_eq!(cold(&empty).map(|_| ()), Err(DenseQpSolveError::EmptyBox { variable: 1 }));
        let nan = RecordedQp::from_rows(&eye, &[0.0, f64::NAN], &[], &[], &[0.0, 0.0], &[1.0, 1.0]);
        assert_eq!(cold(&nan).map(|_| ()), Err(DenseQpSolveError::NotFinite { argument: "q" }));
        let mut short = RecordedQp::from_rows(&eye, &[0.0, 0.0], &[], &[], &[0.0, 0.0], &[1.0, 1.0]);
        short.upper.pop();
        assert!(matches!(cold(&short).map(|_| ()), Err(DenseQpSolveError::WrongDimensions { argument: "upper", .. })));
        let mut small = DenseQp::new(1, 0, SETTINGS);
        assert!(matches!(small.solve(&nan.problem(), &nan.warm_start), Err(DenseQpSolveError::WrongDimensions { argument: "q", .. })));
    }
}
