//! Readers of the formats real data comes in.

pub mod dataset;
pub mod furelise;
pub mod midi;
pub mod pickle;
pub mod pig;
