//! Readers of the formats real data comes in.

pub mod pig;
