//! What a model file must pass before ort sees it. Both backends run behind a C boundary, and
//! a Rust panic there cannot unwind: it aborts the process. Fuzzing the model files found two
//! such panics — ort-tract unwrapping a C string made of an input name that holds a NUL byte,
//! and tract-onnx indexing a graph output that no node makes — so a corrupt or hostile
//! `--models` file killed `tipiano` instead of being refused by name. Here the names are
//! checked ([`crate::onnx_names`]) and, for tract, tract's own parse and optimisation (what
//! ort-tract runs at commit) are run first where a panic can be caught.

use crate::backend::Backend;
use tract_onnx::prelude::{Framework, InferenceModelExt};

/// `Err` with the reason when `model` must not be handed to ort on `backend`.
pub(crate) fn check(model: &[u8], backend: Backend) -> Result<(), String> {
    if let Some((kind, name)) = crate::onnx_names::name_with_nul(model) {
        return Err(format!(
            "its graph's {kind} \"{name}\" holds a NUL byte, which no runtime can take"
        ));
    }
    match backend {
        Backend::Tract => tract_parses(model),
        // ONNX Runtime turns its own failures into statuses; nothing of ours runs inside it.
        Backend::OnnxRuntime => Ok(()),
    }
}

/// tract-onnx's parse and optimisation of `model`, as ort-tract 0.5 does them
/// (`Session::from_buffer`), with any panic caught ([`data_schema::panics`]). The cost is a
/// second parse of each network at load (lost in the noise of a synthesis run).
fn tract_parses(model: &[u8]) -> Result<(), String> {
    let attempt = || -> Result<(), String> {
        let onnx = tract_onnx::onnx();
        let proto = onnx
            .proto_model_for_read(&mut &model[..])
            .map_err(|e| format!("not a usable ONNX model: {e}"))?;
        let parsed = onnx
            .parse(&proto, None)
            .map_err(|e| format!("not a usable ONNX model: {e:#}"))?;
        parsed
            .model
            .into_optimized()
            .map(drop)
            .map_err(|e| format!("not a usable ONNX model: {e:#}"))
    };
    data_schema::panics::catching(attempt).unwrap_or_else(|panic| {
        Err(format!(
            "not a usable ONNX model: tract cannot read it ({panic})"
        ))
    })
}
