//! Tipiano's shared vocabulary: the conventions every other crate builds on, decided once.
//!
//! # Coordinate frame and units
//! Every position is a [`glam::Vec3`] in **metres** in the *piano frame*, FürElise's (so that
//! its captures and our keyboard share coordinates):
//! - **X** runs front–back, positive towards the pianist. The keys' back ends (where the black
//!   keys start) are at `x = −0.0075`; the white keys' front edge is at `x = 0.1475`.
//! - **Y** runs along the keyboard from low to high. A0's top begins at `y = 0.0012` and C8's
//!   ends at `y = 1.2298`.
//! - **Z** points up, with `z = 0` at the top surface of the white keys at rest.
//!
//! The frame is right-handed (X × Y = Z). Millimetres appear only at the edges — thresholds a
//! user types, figures we print — and are converted in [`units`]. Time is in seconds; motion is
//! sampled at [`units::FrameRate::FURELISE`] (60000/1001 fps) unless a dataset says otherwise.
//!
//! # What is here, and what is not
//! Value types that cannot hold an invalid value ([`Key`], [`Hand`], [`Finger`],
//! [`FingeringCode`], [`Joint`]), the standard keyboard and its meshes ([`keyboard`], [`mesh`]),
//! the on-disk dataset contract ([`dataset`], [`tables`]) with validating readers and atomic
//! writers ([`durable`]). Nothing here decides *behaviour* (how to annotate, score or
//! synthesise): that lives in the crates above, which depend on this one and never the reverse.
//!
//! The one design decision worth knowing: readers validate everything they load and fail with a
//! [`DataError`] naming the file, the row or line and the field, so that every later crate may
//! trust the values it is handed.
#![deny(missing_docs)]

pub mod dataset;
pub mod durable;
mod error;
pub mod hand;
pub mod input;
pub mod joint;
pub mod key;
pub mod keyboard;
pub mod mesh;
pub mod panics;
pub mod parallel;
mod parquet_io;
mod parquet_pages;
pub mod per_hand;
mod piece_id;
pub mod quantile;
pub mod tables;
pub mod timestamp;
pub mod units;
pub mod validate;

pub use error::{DataError, ErrorKind, Location, Missing, Setting};
pub use hand::{Finger, FingeringCode, Hand};
pub use joint::{Joint, Segment};
pub use key::Key;
pub use parquet_io::write_batches;
pub use per_hand::PerHand;
pub use piece_id::PieceId;
pub use timestamp::Timestamp;

/// Version of the on-disk contract described in `data_schema/README.md`. Stored in
/// `dataset.json` and in every Parquet file's key-value metadata; bumped whenever a table
/// gains, loses or changes a column.
pub const SCHEMA_VERSION: u32 = 1;
