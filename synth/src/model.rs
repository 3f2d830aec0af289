//! The learned stages' networks: ONNX files with a model card (JSON) beside each, run through
//! `ort` on one of two backends chosen once per process ([`Backend`]).
//!
//! A network is trusted with nothing. Its card is read and checked against the file's own
//! inputs and outputs before it runs, the inputs Rust gives it are checked against the card,
//! and every value it returns must be finite; each failure names the model file and the tensor.
//! Before ort sees a file, `preflight` refuses what would abort the process inside it.

use crate::features::CONTEXT_WIDTH;
use crate::store::{CARD_CAP, ModelStore, NETWORKS, ONNX_CAP, sha256};
use crate::window::LEN;
use data_schema::DataError;
use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::{Tensor, ValueType};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Which ONNX implementation runs the networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// tract, in pure Rust, compiled in: nothing to install. The default.
    Tract,
    /// ONNX Runtime, loaded at run time from the library `ORT_DYLIB_PATH` names (PyPI's
    /// `onnxruntime` wheel ships one: `site-packages/onnxruntime/capi/libonnxruntime.so.1.NN.0`).
    OnnxRuntime,
}

impl Backend {
    /// `tract` or `onnxruntime`.
    pub fn parse(text: &str) -> Option<Backend> {
        match text {
            "tract" => Some(Backend::Tract),
            "onnxruntime" => Some(Backend::OnnxRuntime),
            _ => None,
        }
    }
}

/// The process's one ort environment and the backend behind it: ort takes its API once per
/// process and never again (BUILD-NOTES.md), so a second backend cannot follow the first.
static ENVIRONMENT: OnceLock<Result<(Backend, ort::environment::Environment), String>> =
    OnceLock::new();

/// The environment for `backend`, made on first use.
fn environment(backend: Backend) -> Result<&'static ort::environment::Environment, DataError> {
    let made = ENVIRONMENT.get_or_init(|| {
        install_api(backend)?;
        ort::init()
            .build()
            .map(|env| (backend, env))
            .map_err(|e| format!("cannot start the ONNX environment: {e}"))
    });
    match made {
        Ok((b, env)) if *b == backend => Ok(env),
        Ok((b, _)) => Err(DataError::invalid(
            Path::new("--backend"),
            format!("this process already runs networks on {b:?}; one backend per process"),
        )),
        Err(message) => Err(DataError::invalid(Path::new("--backend"), message.clone())),
    }
}

/// Hands ort the API of `backend`. For ONNX Runtime the library is opened here and kept for
/// the process: with `alternative-backend` on, ort never installs a loaded library's API by
/// itself (BUILD-NOTES.md, "tract and ONNX Runtime in one binary").
fn install_api(backend: Backend) -> Result<(), String> {
    let api = match backend {
        Backend::Tract => ort_tract::api(),
        Backend::OnnxRuntime => {
            let path = std::env::var_os("ORT_DYLIB_PATH").filter(|p| !p.is_empty()).ok_or(
                "--backend onnxruntime needs ORT_DYLIB_PATH: the path of libonnxruntime.so.1.NN.0 \
                 (`pip install onnxruntime` puts it in site-packages/onnxruntime/capi/)",
            )?;
            let path = PathBuf::from(path);
            // SAFETY: loading a shared library runs its initialisers; the user named it as
            // ONNX Runtime, and it stays loaded for the rest of the process.
            let library = unsafe { libloading::Library::new(&path) }
                .map_err(|e| format!("ORT_DYLIB_PATH={}: cannot load it: {e}", path.display()))?;
            let library: &'static libloading::Library = Box::leak(Box::new(library));
            // SAFETY: `OrtGetApiBase` has this signature in every ONNX Runtime release.
            let get_base = unsafe {
                library
                    .get::<unsafe extern "C" fn() -> *const ort::sys::OrtApiBase>(b"OrtGetApiBase")
            }
            .map_err(|_| {
                format!(
                    "ORT_DYLIB_PATH={}: not ONNX Runtime (no OrtGetApiBase)",
                    path.display()
                )
            })?;
            // SAFETY: the base and the API it returns live as long as the library, which is
            // never unloaded; the API is checked for null before it is read.
            unsafe {
                let base = get_base();
                if base.is_null() {
                    return Err(format!("ORT_DYLIB_PATH={}: no API base", path.display()));
                }
                let api = ((*base).GetApi)(ort::sys::ORT_API_VERSION);
                if api.is_null() {
                    return Err(format!(
                        "ORT_DYLIB_PATH={}: this ONNX Runtime does not offer API version {} \
                         (ONNX Runtime 1.{} or newer is needed)",
                        path.display(),
                        ort::sys::ORT_API_VERSION,
                        ort::sys::ORT_API_VERSION
                    ));
                }
                std::ptr::read(api)
            }
        }
    };
    ort::set_api(api);
    Ok(())
}

/// One tensor as a model card describes it.
#[derive(Clone, Debug, Deserialize)]
pub struct TensorSpec {
    /// Its name in the graph.
    pub name: String,
    /// `["batch", 480, width]`.
    pub shape: Vec<serde_json::Value>,
}

impl TensorSpec {
    /// The last dimension, where the card gives a `["batch", 480, width]` shape.
    fn width(&self) -> Option<usize> {
        match self.shape.as_slice() {
            [batch, frames, width] if batch.is_string() && frames.as_u64() == Some(LEN as u64) => {
                width.as_u64().map(|w| w as usize)
            }
            _ => None,
        }
    }
}

/// What a card says about the training run.
#[derive(Clone, Debug, Deserialize)]
pub struct Training {
    /// The pieces the network was trained on: never scored without `--allow-leakage`.
    pub train_pieces: Vec<String>,
    /// The pieces it was validated on (early choices were made on them).
    #[serde(default)]
    pub val_pieces: Vec<String>,
    /// The dataset's name.
    pub dataset: String,
    /// The seed.
    pub seed: u64,
}

/// A model card, `<name>.json` beside `<name>.onnx` (written by `python -m train`).
#[derive(Clone, Debug, Deserialize)]
pub struct Card {
    /// `r1`, `r2`, `wrist`, `pose` or `pose_refine`.
    pub model: String,
    /// The cascade stage the network is (`2.1`, `2.2`, `3`, `4.1`, `4.2`).
    #[serde(default)]
    pub stage: Option<String>,
    /// The SHA-256 of the ONNX file the card describes (lower-case hex).
    #[serde(default)]
    pub sha256: Option<String>,
    /// The inputs, in graph order.
    pub inputs: Vec<TensorSpec>,
    /// The outputs.
    pub outputs: Vec<TensorSpec>,
    /// Provenance.
    pub training: Training,
    /// Stage 4's hand when no motion gives the pianist's: bone lengths, metres.
    #[serde(default)]
    pub default_bones_m: Option<Vec<f32>>,
}

/// A network ready to run, and what it expects.
pub struct Network {
    path: PathBuf,
    session: Session,
    /// Its card.
    pub card: Card,
    inputs: Vec<(String, usize)>,
    output: (String, usize),
}

impl Network {
    /// Loads `<name>.onnx` of `store` with its card on `backend`, checking that the card is
    /// the one of network `name` at the stage [`crate::store::NETWORKS`] gives it, that the
    /// file is the one the card describes (its SHA-256), that the file's inputs and outputs
    /// are the card's, and that the card's are `inputs` (name, width) and `output`.
    pub fn load(
        store: &ModelStore,
        name: &str,
        backend: Backend,
        inputs: &[(&str, usize)],
        output: (&str, usize),
    ) -> Result<Network, DataError> {
        let path = store.path(&format!("{name}.onnx"));
        let card_path = store.path(&format!("{name}.json"));
        let text = store.read(&format!("{name}.json"), CARD_CAP)?;
        let card: Card = serde_json::from_slice(&text)
            .map_err(|e| DataError::invalid(&card_path, format!("not a model card: {e}")))?;
        let stage = NETWORKS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, stage)| *stage)
            .expect("a network of the cascade");
        if card.model != name || card.stage.as_deref() != Some(stage) {
            return Err(DataError::invalid(
                &card_path,
                format!(
                    "is the card of {} (stage {}), where network {name} (stage {stage}) is asked for",
                    card.model,
                    card.stage.as_deref().unwrap_or("not given")
                ),
            )
            .in_field("model"));
        }
        let widths =
            |specs: &[TensorSpec], what: &str| -> Result<Vec<(String, usize)>, DataError> {
                specs
                    .iter()
                    .map(|s| {
                        s.width().map(|w| (s.name.clone(), w)).ok_or_else(|| {
                        DataError::invalid(
                            &card_path,
                            format!(
                                "{what} `{}` has shape {:?}; expected [\"batch\", {LEN}, width]",
                                s.name, s.shape
                            ),
                        )
                    })
                    })
                    .collect()
            };
        let card_inputs = widths(&card.inputs, "input")?;
        let card_outputs = widths(&card.outputs, "output")?;
        let wanted: Vec<(String, usize)> =
            inputs.iter().map(|&(n, w)| (n.to_string(), w)).collect();
        if card_inputs != wanted {
            let context_differs = card_inputs
                .iter()
                .zip(&wanted)
                .any(|(c, w)| c.0 == "context" && w.0 == "context" && c.1 != w.1);
            let hint = if context_differs {
                format!(
                    " (the context is {CONTEXT_WIDTH} values from the notes plus those of \
                     --embeddings: a network trained with embeddings needs the same kind, one \
                     trained without needs none)"
                )
            } else {
                String::new()
            };
            return Err(DataError::invalid(
                &card_path,
                format!("inputs are {card_inputs:?}; this run gives {name} {wanted:?}{hint}"),
            ));
        }
        if card_outputs != [(output.0.to_string(), output.1)] {
            return Err(DataError::invalid(
                &card_path,
                format!(
                    "outputs are {card_outputs:?}; this Tipiano reads [({:?}, {})]",
                    output.0, output.1
                ),
            ));
        }
        let bytes = store.read(&format!("{name}.onnx"), ONNX_CAP)?;
        let actual = sha256(&bytes);
        match card.sha256.as_deref() {
            Some(kept) if kept.eq_ignore_ascii_case(&actual) => {}
            kept => {
                return Err(DataError::invalid(
                    &path,
                    format!(
                        "is not the file its card {} describes: the card records SHA-256 {}, the \
                         file's is {actual} (changed or damaged since it was trained; export it \
                         again, or restore it)",
                        card_path.display(),
                        kept.unwrap_or("none")
                    ),
                ));
            }
        }
        crate::preflight::check(&bytes, backend).map_err(|m| DataError::invalid(&path, m))?;
        let env = environment(backend)?;
        let not_loaded =
            |e: ort::Error| DataError::invalid(&path, format!("not a usable ONNX model: {e}"));
        let session = Session::builder(env)
            .map_err(not_loaded)?
            .with_optimization_level(GraphOptimizationLevel::Level3)
            .map_err(|e| not_loaded(e.into()))?
            .commit_from_memory(&bytes)
            .map_err(not_loaded)?;
        let graph = |outlets: &[ort::value::Outlet]| -> Vec<(String, Option<usize>)> {
            outlets
                .iter()
                .map(|o| {
                    let width = match o.dtype() {
                        ValueType::Tensor { shape, .. }
                            if shape.len() == 3 && shape[1] == LEN as i64 && shape[2] > 0 =>
                        {
                            Some(shape[2] as usize)
                        }
                        _ => None,
                    };
                    (o.name().to_string(), width)
                })
                .collect()
        };
        let as_card = |v: &[(String, usize)]| -> Vec<(String, Option<usize>)> {
            v.iter().map(|(n, w)| (n.clone(), Some(*w))).collect()
        };
        let (file_inputs, file_outputs) = (graph(session.inputs()), graph(session.outputs()));
        if file_inputs != as_card(&card_inputs) || file_outputs != as_card(&card_outputs) {
            return Err(DataError::invalid(
                &path,
                format!(
                    "the model's tensors {file_inputs:?} → {file_outputs:?} are not those of its card \
                     {} ({card_inputs:?} → {card_outputs:?})",
                    card_path.display()
                ),
            ));
        }
        Ok(Network {
            path,
            session,
            card,
            inputs: card_inputs,
            output: card_outputs[0].clone(),
        })
    }

    /// The model file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Runs a batch of `batch` windows: `inputs[i]` is the card's `i`-th input, `batch × 480 ×
    /// width` values. Returns the output, checked finite.
    pub fn run(&mut self, batch: usize, inputs: Vec<Vec<f32>>) -> Result<Vec<f32>, DataError> {
        let mut values = Vec::with_capacity(inputs.len());
        for ((name, width), data) in self.inputs.iter().zip(inputs) {
            if data.len() != batch * LEN * width {
                return Err(DataError::invalid(
                    &self.path,
                    format!(
                        "input `{name}`: {} values for {batch} windows of {LEN} × {width}",
                        data.len()
                    ),
                ));
            }
            let tensor = Tensor::from_array(([batch, LEN, *width], data))
                .map_err(|e| DataError::invalid(&self.path, format!("input `{name}`: {e}")))?;
            values.push((name.clone(), tensor.into_dyn()));
        }
        let path = self.path.clone();
        let (out_name, out_width) = self.output.clone();
        let outputs = self
            .session
            .run(values)
            .map_err(|e| DataError::invalid(&path, format!("running it failed: {e}")))?;
        let (shape, data) = outputs[out_name.as_str()]
            .try_extract_tensor::<f32>()
            .map_err(|e| DataError::invalid(&path, format!("output `{out_name}`: {e}")))?;
        if shape.as_ref() != [batch as i64, LEN as i64, out_width as i64] {
            return Err(DataError::invalid(
                &path,
                format!(
                    "output `{out_name}` has shape {shape:?}, expected [{batch}, {LEN}, {out_width}]"
                ),
            ));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(DataError::invalid(
                &path,
                format!(
                    "output `{out_name}` holds {} (window {} of the batch, frame {}): the network's \
                     weights or inputs are broken",
                    data[i],
                    i / (LEN * out_width),
                    i / out_width % LEN
                ),
            ));
        }
        Ok(data.to_vec())
    }
}
