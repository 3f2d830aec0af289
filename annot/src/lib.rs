//! Fingering annotation: the rule-based extractor that proposes which finger pressed each
//! note, the review queues pianists correct in a spreadsheet, the safe re-import of their
//! files with an audit trail, and gesture boundaries.
//!
//! The design decision: a reviewer's word is final and stored as such (`source = human`);
//! nothing the extractor does touches it, and every write of the dataset is atomic, so an
//! annotator's work survives reruns and crashes.
#![deny(missing_docs)]

pub mod accuracy;
pub mod apply;
pub mod assign;
pub mod audit;
pub mod boundaries;
pub mod evidence;
pub mod extract;
pub mod frames;
pub mod picture;
pub mod queue;
pub mod review_file;
pub mod sequence;
pub mod status;
