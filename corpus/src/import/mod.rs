//! Readers of the formats real data comes in.

pub mod dataset;
pub mod midi;
pub mod pig;
