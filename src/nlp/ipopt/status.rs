//! Ipopt's return status (`ApplicationReturnStatus`, as re-exported by ipopt-sys's CNLP shim as
//! `CNLP_ApplicationReturnStatus`) with the meaning Ipopt's documentation gives each value and
//! the predicates the workspace driver branches on.

use std::fmt;

use crate::nlp::solver::{FailReason, Outcome};

/// How an Ipopt solve ended. The raw codes are those of Ipopt's `ApplicationReturnStatus`
/// (`IpReturnCodes_inc.h`), which CNLP passes through unchanged.
///
/// `SolvedToAcceptableLevel` is deliberately *not* a success: [`is_success`](Self::is_success)
/// is true for [`SolveSucceeded`](Self::SolveSucceeded) only; use
/// [`is_acceptable`](Self::is_acceptable) to accept both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IpoptStatus {
    /// `Solve_Succeeded` (0), "Optimal Solution Found": a (locally) optimal point was found
    /// within the desired tolerances (`tol`, `dual_inf_tol`, `constr_viol_tol`,
    /// `compl_inf_tol`).
    SolveSucceeded,
    /// `Solved_To_Acceptable_Level` (1): the desired tolerances were not reached, but the last
    /// `acceptable_iter` iterates satisfied the "acceptable" tolerances (`acceptable_tol` etc.).
    /// Typical when the desired tolerance is too tight for the problem's scaling.
    SolvedToAcceptableLevel,
    /// `Infeasible_Problem_Detected` (2), "Converged to a point of local infeasibility": the
    /// restoration phase converged to a minimizer of the constraint violation (ℓ1 norm) that is
    /// not feasible. The problem may be infeasible, or the algorithm is stuck at a locally
    /// infeasible point; the returned point is that minimizer.
    InfeasibleProblemDetected,
    /// `Search_Direction_Becomes_Too_Small` (3): Ipopt computes very small steps and makes
    /// very little progress, e.g. when the problem is solved to the best accuracy the scaling
    /// permits.
    SearchDirectionBecomesTooSmall,
    /// `Diverging_Iterates` (4): the max-norm of the iterates exceeded `diverging_iterates_tol`;
    /// the problem may be unbounded below.
    DivergingIterates,
    /// `User_Requested_Stop` (5): the intermediate callback returned false (our adapter also
    /// does this after a callback panicked or broke the buffer-size contract).
    UserRequestedStop,
    /// `Feasible_Point_Found` (6): the problem is square (as many equality constraints as free
    /// variables) and a feasible point was found.
    FeasiblePointFound,
    /// `Maximum_Iterations_Exceeded` (-1): `max_iter` iterations were taken.
    MaximumIterationsExceeded,
    /// `Restoration_Failed` (-2): the feasibility restoration phase could not find a point
    /// acceptable to the filter line search. The problem may be highly degenerate, violate a
    /// constraint qualification, or the derivatives may be wrong.
    RestorationFailed,
    /// `Error_In_Step_Computation` (-3): no search direction could be computed despite several
    /// modifications of the iteration matrix (regularization became too large), e.g. because
    /// the Hessian holds NaN or Inf.
    ErrorInStepComputation,
    /// `Maximum_CpuTime_Exceeded` (-4): the process CPU time exceeded `max_cpu_time`.
    MaximumCpuTimeExceeded,
    /// `Not_Enough_Degrees_Of_Freedom` (-10): more equality constraints than free variables
    /// (fixed variables are removed by default).
    NotEnoughDegreesOfFreedom,
    /// `Invalid_Problem_Definition` (-11): the problem definition is invalid, e.g. a lower
    /// bound above its upper bound, or a callback failed while Ipopt read the problem.
    InvalidProblemDefinition,
    /// `Invalid_Option` (-12): an option (e.g. from an options file) is invalid; Ipopt prints the
    /// details.
    InvalidOption,
    /// `Invalid_Number_Detected` (-13): a function or derivative value was NaN or Inf where
    /// Ipopt could not recover (e.g. at the starting point).
    InvalidNumberDetected,
    /// `Unrecoverable_Exception` (-100): an Ipopt exception was thrown that Ipopt could not
    /// handle.
    UnrecoverableException,
    /// `NonIpopt_Exception_Thrown` (-101): a non-Ipopt (e.g. `std::bad_alloc` or third-party)
    /// exception was caught.
    NonIpoptExceptionThrown,
    /// `Insufficient_Memory` (-102): a memory allocation failed; the problem may be too large.
    InsufficientMemory,
    /// `Internal_Error` (-199): an unknown internal error; CNLP also maps Ipopt statuses it does
    /// not know to this value.
    InternalError,
    /// A raw value that is none of the above.
    Unknown(i32),
}

/// Every known status with its raw code, in Ipopt's order.
const TABLE: [(IpoptStatus, i32, &str); 19] = [
    (IpoptStatus::SolveSucceeded, 0, "solve_succeeded"),
    (
        IpoptStatus::SolvedToAcceptableLevel,
        1,
        "solved_to_acceptable_level",
    ),
    (
        IpoptStatus::InfeasibleProblemDetected,
        2,
        "infeasible_problem_detected",
    ),
    (
        IpoptStatus::SearchDirectionBecomesTooSmall,
        3,
        "search_direction_becomes_too_small",
    ),
    (IpoptStatus::DivergingIterates, 4, "diverging_iterates"),
    (IpoptStatus::UserRequestedStop, 5, "user_requested_stop"),
    (IpoptStatus::FeasiblePointFound, 6, "feasible_point_found"),
    (
        IpoptStatus::MaximumIterationsExceeded,
        -1,
        "maximum_iterations_exceeded",
    ),
    (IpoptStatus::RestorationFailed, -2, "restoration_failed"),
    (
        IpoptStatus::ErrorInStepComputation,
        -3,
        "error_in_step_computation",
    ),
    (
        IpoptStatus::MaximumCpuTimeExceeded,
        -4,
        "maximum_cpu_time_exceeded",
    ),
    (
        IpoptStatus::NotEnoughDegreesOfFreedom,
        -10,
        "not_enough_degrees_of_freedom",
    ),
    (
        IpoptStatus::InvalidProblemDefinition,
        -11,
        "invalid_problem_definition",
    ),
    (IpoptStatus::InvalidOption, -12, "invalid_option"),
    (
        IpoptStatus::InvalidNumberDetected,
        -13,
        "invalid_number_detected",
    ),
    (
        IpoptStatus::UnrecoverableException,
        -100,
        "unrecoverable_exception",
    ),
    (
        IpoptStatus::NonIpoptExceptionThrown,
        -101,
        "non_ipopt_exception_thrown",
    ),
    (IpoptStatus::InsufficientMemory, -102, "insufficient_memory"),
    (IpoptStatus::InternalError, -199, "internal_error"),
];

impl IpoptStatus {
    /// All known (non-`Unknown`) statuses.
    pub fn all() -> impl Iterator<Item = IpoptStatus> {
        TABLE.iter().map(|&(s, _, _)| s)
    }

    /// The status for a raw `ApplicationReturnStatus` code; unknown codes become `Unknown`.
    pub fn from_raw(raw: i32) -> Self {
        TABLE
            .iter()
            .find(|&&(_, r, _)| r == raw)
            .map_or(IpoptStatus::Unknown(raw), |&(s, _, _)| s)
    }

    /// The raw `ApplicationReturnStatus` code.
    pub fn to_raw(self) -> i32 {
        match self {
            IpoptStatus::Unknown(raw) => raw,
            known => TABLE
                .iter()
                .find(|&&(s, _, _)| s == known)
                .map_or(i32::MIN, |&(_, r, _)| r),
        }
    }

    /// Stable snake_case name for CSV/JSON output (`"unknown"` for every `Unknown` code; the
    /// code itself is in [`to_raw`](Self::to_raw) and in `Display`).
    pub fn as_str(self) -> &'static str {
        match self {
            IpoptStatus::Unknown(_) => "unknown",
            known => TABLE
                .iter()
                .find(|&&(s, _, _)| s == known)
                .map_or("unknown", |&(_, _, name)| name),
        }
    }

    /// The status named by [`as_str`](Self::as_str) (`"unknown"` gives `Unknown(0)`); None for
    /// any other text.
    pub fn from_name(name: &str) -> Option<Self> {
        if name == "unknown" {
            return Some(IpoptStatus::Unknown(0));
        }
        TABLE
            .iter()
            .find(|&&(_, _, n)| n == name)
            .map(|&(s, _, _)| s)
    }

    /// True for `SolveSucceeded` only: converged to the desired tolerances.
    pub fn is_success(self) -> bool {
        self == IpoptStatus::SolveSucceeded
    }

    /// True for `SolveSucceeded` and `SolvedToAcceptableLevel`: the final point is a usable
    /// (approximate) local optimum.
    pub fn is_acceptable(self) -> bool {
        matches!(
            self,
            IpoptStatus::SolveSucceeded | IpoptStatus::SolvedToAcceptableLevel
        )
    }

    /// True for `InfeasibleProblemDetected`: Ipopt believes the constraints cannot be met (the
    /// final point locally minimises the constraint violation).
    pub fn is_infeasible(self) -> bool {
        self == IpoptStatus::InfeasibleProblemDetected
    }

    /// True for `UserRequestedStop`: the intermediate callback asked to stop.
    pub fn is_user_stop(self) -> bool {
        self == IpoptStatus::UserRequestedStop
    }

    /// True for `MaximumIterationsExceeded` and `MaximumCpuTimeExceeded`: a budget ran out
    /// (also counted by [`is_failure`](Self::is_failure)).
    pub fn is_limit(self) -> bool {
        matches!(
            self,
            IpoptStatus::MaximumIterationsExceeded | IpoptStatus::MaximumCpuTimeExceeded
        )
    }

    /// True when the solve produced neither an acceptable optimum, nor an infeasibility
    /// verdict, nor a user stop, nor a feasible point of a square problem: algorithmic
    /// trouble, exhausted budgets, invalid problems/options, exceptions and unknown codes.
    pub fn is_failure(self) -> bool {
        !(self.is_acceptable()
            || self.is_infeasible()
            || self.is_user_stop()
            || self == IpoptStatus::FeasiblePointFound)
    }
}

impl fmt::Display for IpoptStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IpoptStatus::Unknown(raw) => write!(f, "unknown({raw})"),
            known => f.write_str(known.as_str()),
        }
    }
}

/// Ipopt's verdict in the solver-neutral words of [`crate::nlp::solver`].
impl From<IpoptStatus> for Outcome {
    fn from(s: IpoptStatus) -> Outcome {
        use IpoptStatus::*;
        match s {
            SolveSucceeded => Outcome::Converged,
            SolvedToAcceptableLevel => Outcome::Acceptable,
            InfeasibleProblemDetected => Outcome::NoEquilibrium,
            MaximumIterationsExceeded => Outcome::IterationLimit,
            SearchDirectionBecomesTooSmall => Outcome::Failed(FailReason::Stalled),
            ErrorInStepComputation => Outcome::Failed(FailReason::NoStep),
            InvalidNumberDetected => Outcome::Failed(FailReason::InvalidNumber),
            RestorationFailed => Outcome::Failed(FailReason::RestorationFailed),
            DivergingIterates => Outcome::Failed(FailReason::Diverging),
            MaximumCpuTimeExceeded => Outcome::Failed(FailReason::TimeLimit),
            UserRequestedStop => Outcome::Failed(FailReason::Stopped),
            // A square problem's feasible point is no optimum of ours (the ray problem always
            // has more variables than equality constraints).
            FeasiblePointFound
            | NotEnoughDegreesOfFreedom
            | InvalidProblemDefinition
            | InvalidOption => Outcome::Failed(FailReason::Rejected),
            UnrecoverableException
            | NonIpoptExceptionThrown
            | InsufficientMemory
            | InternalError
            | Unknown(_) => Outcome::Failed(FailReason::SolverError),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn raw_round_trip_and_unique_names() {
        let mut names = HashSet::new();
        let mut raws = HashSet::new();
        for s in IpoptStatus::all() {
            assert_eq!(IpoptStatus::from_raw(s.to_raw()), s);
            assert!(names.insert(s.as_str()), "duplicate name {}", s.as_str());
            assert!(raws.insert(s.to_raw()));
            assert_eq!(s.to_string(), s.as_str());
            assert!(
                s.as_str()
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c == '_')
            );
        }
        assert_eq!(names.len(), 19);
    }

    #[test]
    fn unknown_codes() {
        for raw in [7, -5, -14, -200, i32::MAX] {
            let s = IpoptStatus::from_raw(raw);
            assert_eq!(s, IpoptStatus::Unknown(raw));
            assert_eq!(s.to_raw(), raw);
            assert_eq!(s.as_str(), "unknown");
            assert_eq!(s.to_string(), format!("unknown({raw})"));
            assert!(s.is_failure() && !s.is_acceptable());
        }
    }

    /// Each outcome's word is the word of the Ipopt status it maps from, when there is one,
    /// so `boundary.csv` spells Ipopt solves as before.
    #[test]
    fn outcomes_keep_ipopt_words() {
        for s in IpoptStatus::all() {
            let o = Outcome::from(s);
            assert_eq!(o.is_acceptable(), s.is_acceptable(), "{s}");
            let many_to_one = matches!(
                o,
                Outcome::Failed(FailReason::Rejected | FailReason::SolverError)
            );
            if !many_to_one {
                assert_eq!(o.as_str(), s.as_str());
            }
        }
        for r in FailReason::all() {
            assert!(
                IpoptStatus::from_name(r.as_str()).is_some(),
                "{}",
                r.as_str()
            );
        }
        // Every word an Ipopt solve ever wrote reads back as the outcome it maps to.
        for s in IpoptStatus::all() {
            assert_eq!(
                Outcome::from_name(s.as_str()),
                Some(Outcome::from(s)),
                "{s}"
            );
        }
        assert_eq!(
            Outcome::from(IpoptStatus::Unknown(7)),
            Outcome::Failed(FailReason::SolverError)
        );
    }

    #[test]
    fn predicates() {
        use IpoptStatus::*;
        assert!(SolveSucceeded.is_success() && SolveSucceeded.is_acceptable());
        assert!(!SolvedToAcceptableLevel.is_success() && SolvedToAcceptableLevel.is_acceptable());
        assert!(InfeasibleProblemDetected.is_infeasible());
        assert!(!InfeasibleProblemDetected.is_failure());
        assert!(UserRequestedStop.is_user_stop() && !UserRequestedStop.is_failure());
        assert!(MaximumIterationsExceeded.is_limit() && MaximumIterationsExceeded.is_failure());
        assert!(MaximumCpuTimeExceeded.is_limit());
        for s in [
            RestorationFailed,
            ErrorInStepComputation,
            InvalidOption,
            InternalError,
            SearchDirectionBecomesTooSmall,
        ] {
            assert!(
                s.is_failure() && !s.is_acceptable() && !s.is_infeasible(),
                "{s}"
            );
        }
        let acceptable: Vec<_> = IpoptStatus::all().filter(|s| s.is_acceptable()).collect();
        assert_eq!(acceptable, vec![SolveSucceeded, SolvedToAcceptableLevel]);
    }
}
