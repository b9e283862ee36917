//! The library's integration tests, as one binary.

mod charts;
mod current_file;
mod experiments;
mod learn_parts;
mod learning;
mod least_time;
mod lockstep;
mod marinenav;
mod maze;
mod parity;
mod parsers;
mod planning;
mod seeds;
mod spaces;
mod traffic;
mod usv;
mod validation;
