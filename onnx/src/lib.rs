//! ONNX networks for every crate that runs one (the synthesis cascade, the ArGNN fingering
//! networks): where they come from ([`store`]: built into the program, or a folder), which
//! implementation runs them ([`backend`]: tract, or ONNX Runtime), and how a file is opened only
//! once its card vouches for it ([`graph`]) and it cannot abort the process ([`preflight`]).
//!
//! What it is not: what a network means. The cascade's windows and ArGNN's notes are checked
//! against the cards by their own crates (`synth::model`, `fingering::argnn`).
#![deny(missing_docs)]

pub mod backend;
pub mod graph;
pub mod onnx_names;
mod preflight;
pub mod store;

pub use backend::Backend;
pub use graph::Card;
pub use store::ModelStore;
