//! Linear algebra with no physics in it, below both `fe` (which assembles into [`SymSparse`])
//! and `modal` (which factors and solves): the sparse symmetric matrix, envelope storage and
//! its factorizations, the RCM ordering, and the small dense eigen-solvers of Lanczos.

pub mod lanes;
pub mod ordering;
pub mod skyline;
pub mod small_eigen;
pub mod sparse;

pub use sparse::{SymSparse, TripletMode};

/// Malformed input to a matrix constructor.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum LinalgError {
    #[error("invalid matrix input: {0}")]
    InvalidInput(&'static str),
}
