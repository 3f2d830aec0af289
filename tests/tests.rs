//! Every integration test of the `tipiano` binary, in one test binary.
//!
//! One binary instead of one per file, the way ripgrep's `tests/tests.rs` does it: each test
//! binary links polars, so eleven of them cost eleven links on two cores; the modules share
//! `common` as ordinary code.

mod common;

mod annot_cli;
mod bad_input_cli;
mod cli;
mod corpus_cli;
mod errors_cli;
mod f1_numpy_agreement;
mod gltf_cli;
mod import_cli;
mod interrupted_cli;
mod metrics_cli;
mod nothing_lost_cli;
mod piano_meshes_cli;
mod pipeline_cli;
mod plan_cli;
mod prior_pandas_agreement;
mod pyarrow_interop;
mod quantile_numpy_agreement;
mod serve_cli;
mod synth_cli;
mod synth_midi_cli;
mod view_cli;
