//! Fingering from notes alone: what the simulated performer fingers its music with, and what
//! synthesis from a MIDI file needs when nobody annotated it.
//!
//! [`planner`] fingers one hand's notes at least biomechanical cost, [`argnn`] with the
//! published ArGNN networks, and [`method`] puts them behind one trait with `auto`, the two
//! combined; [`repair`] makes any of their fingerings playable ([`playability`] says what is
//! not). [`hands`] first says which hand plays each note where the file does not (no hand
//! names, and no two tracks that keep to their registers).
#![deny(missing_docs)]

pub mod argnn;
mod exercise;
pub mod hands;
pub mod method;
mod opening;
pub mod planner;
pub mod playability;
pub mod repair;
mod stretch;
#[cfg(test)]
mod test_lines;
mod way_back;

/// How often a guess (the planner's finger, the assigned hand) agrees with a reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Agreement {
    /// Notes whose guess is the reference's (for fingers: the pressing finger of a substitution).
    pub matched: usize,
    /// Notes compared.
    pub notes: usize,
}

impl Agreement {
    /// The general match rate, 0..=1 (`None` without notes).
    pub fn rate(&self) -> Option<f64> {
        (self.notes > 0).then(|| self.matched as f64 / self.notes as f64)
    }

    /// Both counts added.
    pub fn add(&mut self, other: Agreement) {
        self.matched += other.matched;
        self.notes += other.notes;
    }
}
