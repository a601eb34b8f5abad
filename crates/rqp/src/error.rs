//! Errors that stop a solve before it starts (misuse and bad input), as opposed to the
//! numerical outcomes reported by [`crate::Status`].

/// A solve that could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Dimension {
        /// Which vector.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A lower bound exceeds its upper bound, or a bound is NaN.
    #[error("bounds of variable {index} are inconsistent: lower {lower} > upper {upper} (need lower <= upper, no NaN)")]
    InconsistentBounds {
        /// Variable index.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// A step limit is not positive.
    #[error("step limit of variable {index} is {value}, expected a number > 0 (or +inf)")]
    InvalidStepLimit {
        /// Variable index.
        index: usize,
        /// The limit given.
        value: f64,
    },
    /// The starting point has a non-finite entry.
    #[error("starting point x0[{index}] = {value} is not finite")]
    NonFiniteStart {
        /// Variable index.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A setting is out of range.
    #[error("setting `{field}` = {value} is invalid, expected {expected}")]
    InvalidSetting {
        /// Field name in [`crate::Settings`].
        field: &'static str,
        /// Value given.
        value: f64,
        /// What would be accepted.
        expected: &'static str,
    },
    /// The evaluation at the starting point failed, so there is nothing to iterate from.
    #[error("evaluation at the starting point failed: {0}")]
    StartEvaluation(String),
}
