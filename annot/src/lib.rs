//! Fingering annotation: the rule-based extractor that proposes which finger pressed each
//! note, the review queues pianists correct in a spreadsheet, the safe re-import of their
//! files with an audit trail, and gesture boundaries.
//!
//! The design decision: a reviewer's word is final and stored as such (`source = human`);
//! nothing the extractor does touches it, and every write of the dataset is atomic, so an
//! annotator's work survives reruns and crashes.
#![deny(missing_docs)]

//!
//! Each `annot` command is one call: [`extract::run`], [`queue::queue`], [`apply::apply`],
//! [`status::of_dataset`], [`boundaries::run`], [`frames::write_all`]. How the extractor weighs
//! its evidence (`evidence`, `assign`, `sequence`) and draws a queued note (`picture`) is
//! internal.

pub mod accuracy;
pub mod apply;
mod assign;
pub mod audit;
pub mod boundaries;
mod evidence;
pub mod extract;
pub mod frames;
mod picture;
pub mod queue;
pub mod review_file;
mod sequence;
pub mod serve;
pub mod status;
pub mod views;
