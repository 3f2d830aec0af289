//! Scores motion against notes: which keys the fingertips press, how that compares with the
//! keys the MIDI says sound, how far joints are from the truth, how jerky they move, and how
//! sure we can be of a difference between two methods.
//!
//! What it is not: it never changes a dataset, and it never decides a fingering (the
//! `annot` crate does, reusing [`contact`]).
//!
//! The design decision: every frame's key state is a 128-bit mask (88 keys fit), so set
//! operations on "keys detected" and "keys sounding" are a few instructions, and the only
//! expensive step left — which key lies under a fingertip — is asked only for fingertips low
//! enough to press anything. That question is answered by the key meshes through a BVH
//! ([`contact`]); a cell grid over the keyboard (`key_grid`) caches the answer wherever it is
//! the same for a whole 0.5 mm cell, so only points near an edge reach the triangles.
//!
//! Every score goes through a [`scorer::Scorer`], which reads the notes, the fingering and the
//! key geometry of a dataset once and scores motion held in memory; each `metrics` command is
//! one call into [`report`], a thin user of it. The per-frame key masks (`frames`), the grid and
//! the tallies (`f1`) are internal.
#![deny(missing_docs)]

pub mod contact;
mod f1;
mod frames;
mod key_grid;
pub mod pose;
pub mod report;
pub mod scorer;
pub mod skeleton;
pub mod stats;
pub mod validity;
pub mod validity_svg;

pub use f1::{Level, Match, Prf, Scope, Tally};
