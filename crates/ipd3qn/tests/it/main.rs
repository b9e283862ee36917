//! The library's integration tests, as one binary.

mod maze;
mod parity;
