//! Damped BFGS.
