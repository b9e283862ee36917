//! The library's integration tests, as one binary.

mod charts;
mod current_file;
mod experiments;
mod learning;
mod least_time;
mod lockstep;
mod maze;
mod parity;
mod parsers;
mod planning;
mod spaces;
mod traffic;
mod usv;
