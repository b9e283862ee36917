//! Results as files: the figures (PNG and SVG, drawn with plotters) that experiments and
//! reports write beside their tables.

pub mod figures;
