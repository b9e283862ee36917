//! The library's integration tests, as one binary.

mod charts;
mod learning;
mod maze;
mod parity;
mod parsers;
mod planning;
mod spaces;
mod usv;
