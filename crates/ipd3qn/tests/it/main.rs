//! The library's integration tests, as one binary.

mod learning;
mod maze;
mod parity;
mod parsers;
mod planning;
mod usv;
