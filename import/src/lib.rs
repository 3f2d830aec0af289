//! Real data into the dataset layout: FürElise release folders, MIDI performances and PIG
//! fingering files in; a dataset out, all or nothing. And back out again: a piece's fingering
//! as a PIG file.
//!
//! What it is not: it never invents data. Everything a file does not say (period, difficulty)
//! comes from the caller, and nothing simulated is mixed in (the simulated performer is the
//! `corpus` crate, which reads real MIDI through [`midi`] to perform it).
//!
//! The design decision: every reader of outside bytes ([`midi`], [`pig`], [`pickle`]) is a
//! parser that refuses what it does not understand with an error naming the file and place,
//! and every importer writes into a staging folder renamed into place only when every file
//! has read cleanly ([`data_schema::durable::staging`]), so a bad file never leaves half a dataset.
#![deny(missing_docs)]

mod dataset;
pub mod furelise;
pub mod midi;
pub mod pickle;
pub mod pig;
pub mod plausibility;
pub mod register;

pub use dataset::{
    ImportMeta, ImportSummary, PIECES_META_COLUMNS, PiecesMeta, export_pig, import_midi,
    import_pig, read_midi, write_midi,
};
pub use furelise::{FureliseOptions, import_furelise};

use data_schema::DataError;
use std::path::{Path, PathBuf};

/// The formats real data comes in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Standard MIDI files, one performance each.
    Midi,
    /// A FürElise release folder.
    Furelise,
    /// PIG fingering files.
    Pig,
}

impl Format {
    /// The format's name as people write it.
    pub fn name(self) -> &'static str {
        match self {
            Format::Midi => "MIDI",
            Format::Furelise => "FürElise",
            Format::Pig => "PIG",
        }
    }

    /// Whether its files are performances, with a sustain pedal and notes that may fall outside
    /// the 88 keys (PIG files are scores of notes and fingers).
    pub fn is_performance(self) -> bool {
        !matches!(self, Format::Pig)
    }
}

/// What to import: files of one format.
#[derive(Clone, Copy, Debug)]
pub enum Input<'a> {
    /// MIDI performances ([`import_midi`]).
    Midi(&'a [PathBuf]),
    /// A FürElise release folder ([`import_furelise`]).
    Furelise(&'a Path, &'a FureliseOptions),
    /// PIG fingering files ([`import_pig`]).
    Pig(&'a [PathBuf]),
}

impl Input<'_> {
    /// The input's format.
    pub fn format(self) -> Format {
        match self {
            Input::Midi(_) => Format::Midi,
            Input::Furelise(..) => Format::Furelise,
            Input::Pig(_) => Format::Pig,
        }
    }
}

/// Imports `input` into the new dataset `out`, all or nothing; `progress(done, total)` after
/// each piece of a release.
pub fn import(
    input: Input,
    out: &Path,
    meta: &ImportMeta,
    progress: &dyn Fn(usize, usize),
) -> Result<ImportSummary, DataError> {
    match input {
        Input::Midi(files) => import_midi(files, out, meta),
        Input::Furelise(src, options) => import_furelise(src, out, meta, options, progress),
        Input::Pig(files) => import_pig(files, out, meta),
    }
}
