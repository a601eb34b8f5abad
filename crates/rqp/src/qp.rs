//! Dense QP.
