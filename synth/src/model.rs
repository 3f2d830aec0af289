//! The learned stages' networks: ONNX files with a model card (JSON) beside each, run through
//! `ort` on one of two backends chosen once per process ([`Backend`]).
//!
//! A network is trusted with nothing. Its card is read and checked against the file's own
//! inputs and outputs before it runs, the inputs Rust gives it are checked against the card,
//! and every value it returns must be finite; each failure names the model file and the tensor.
//! Before ort sees a file, `preflight` refuses what would abort the process inside it.

use crate::features::CONTEXT_WIDTH;
use crate::window::LEN;
use data_schema::DataError;
pub use onnx::Backend;
use onnx::ModelStore;
use ort::session::Session;
use ort::value::{Tensor, ValueType};
use prior::Prior;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The prior the networks of `store` were trained with (`prior.parquet` and `prior.json` beside
/// them), used where a dataset has none of its own.
pub fn trained_prior(store: &ModelStore) -> Result<Prior, DataError> {
    use data_schema::dataset::files::{PRIOR, PRIOR_JSON};
    match store {
        ModelStore::Shipped => Prior::from_bytes(
            &store.path(PRIOR),
            &store.read(PRIOR, onnx::store::PRIOR_CAP)?,
            &store.read(PRIOR_JSON, onnx::store::PRIOR_CAP)?,
        ),
        ModelStore::Dir(dir) => Prior::read(&dir.join(PRIOR)),
    }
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
    /// `r1`, `r2`, `wrist`, `pose` or `pose_refine` (checked with the stage and the file's
    /// SHA-256 by [`onnx::Card`]).
    pub model: String,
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
    /// Loads `<name>.onnx` of `store` with its card on `backend` ([`onnx::Card`]: the card of
    /// that network and stage, the file the one it describes), checking that the card's tensors
    /// are `inputs` (name, width) and `output` and that the file's are the card's.
    pub fn load(
        store: &ModelStore,
        name: &str,
        backend: Backend,
        inputs: &[(&str, usize)],
        output: (&str, usize),
    ) -> Result<Network, DataError> {
        let path = store.path(&format!("{name}.onnx"));
        let checked = onnx::Card::read(store, name)?;
        let card_path = checked.path.clone();
        let card: Card = serde_json::from_slice(&checked.bytes)
            .map_err(|e| DataError::invalid(&card_path, format!("not a model card: {e}")))?;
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
        let session = checked.open(store, backend)?;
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

/// How many copies of the networks run batches side by side on `backend`. tract computes each
/// run on the calling thread (its matrix products aside), so one copy per core, at most four
/// (each holds its own graphs); ONNX Runtime spreads every run over the cores itself, so one.
pub fn copies(backend: Backend) -> usize {
    match backend {
        Backend::Tract => std::thread::available_parallelism().map_or(1, |n| n.get().min(4)),
        Backend::OnnxRuntime => 1,
    }
}

/// Runs `work` on every one of `batches`, as many side by side as there are `copies` (each on
/// its own thread with its own copy of the networks), and hands each result to `take` with the
/// batch's index, in the batches' order, a group of batches at a time, so a caller can finish
/// what the batches so far complete before the next group runs. The batches are the same
/// windows whatever the number of copies, so the output does not depend on it.
pub(crate) fn run_batches<C: Send, B: Sync, R: Send>(
    copies: &mut [C],
    batches: &[B],
    work: impl Fn(&mut C, &B) -> Result<R, DataError> + Sync,
    mut take: impl FnMut(usize, &B, R) -> Result<(), DataError>,
) -> Result<(), DataError> {
    let side_by_side = copies.len();
    for (g, group) in batches.chunks(side_by_side).enumerate() {
        for (i, (batch, out)) in group
            .iter()
            .zip(in_parallel(copies, group, &work)?)
            .enumerate()
        {
            take(g * side_by_side + i, batch, out)?;
        }
    }
    Ok(())
}

/// Runs `work` on each of `batches` (at most one per copy), each on its own thread with its
/// own copy of the networks; the results in the batches' order.
fn in_parallel<C: Send, B: Sync, R: Send>(
    copies: &mut [C],
    batches: &[B],
    work: impl Fn(&mut C, &B) -> Result<R, DataError> + Sync,
) -> Result<Vec<R>, DataError> {
    debug_assert!(batches.len() <= copies.len());
    if let [only] = copies {
        return batches.iter().map(|b| work(only, b)).collect();
    }
    let work = &work;
    std::thread::scope(|scope| {
        let running: Vec<_> = copies
            .iter_mut()
            .zip(batches)
            .map(|(copy, batch)| scope.spawn(move || work(copy, batch)))
            .collect();
        running
            .into_iter()
            .map(|r| {
                r.join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn batches_run_side_by_side_come_back_in_order_each_on_its_own_copy() {
        // Each copy records the batches it ran; the results keep the batches' order.
        let mut copies: Vec<Vec<usize>> = vec![Vec::new(); 3];
        let batches = [7usize, 8, 9];
        let out = in_parallel(&mut copies, &batches, |ran, &b| {
            ran.push(b);
            Ok(b * 10)
        })
        .unwrap();
        assert_eq!(out, [70, 80, 90]);
        assert_eq!(copies, [vec![7], vec![8], vec![9]]);
        // Fewer batches than copies (the last group of a pass): the spare copies idle.
        let out = in_parallel(&mut copies, &batches[..1], |ran, &b| {
            ran.push(b);
            Ok(b)
        })
        .unwrap();
        assert_eq!(out, [7]);
        assert_eq!(copies[1..], [vec![8], vec![9]]);
        // A failing batch fails the group with its own error.
        let failed = in_parallel(&mut copies, &batches, |_, &b| {
            if b == 8 {
                Err(DataError::invalid(Path::new("r1.onnx"), "batch 8 failed"))
            } else {
                Ok(b)
            }
        })
        .unwrap_err();
        assert!(failed.to_string().contains("batch 8 failed"), "{failed}");
        // Five batches on two copies: three groups, every result taken once, in order.
        let mut taken = Vec::new();
        run_batches(
            &mut copies[..2],
            &[1usize, 2, 3, 4, 5],
            |_, &b| Ok(b * 10),
            |i, &b, out| {
                taken.push((i, b, out));
                Ok(())
            },
        )
        .unwrap();
        let expected: Vec<(usize, usize, usize)> =
            (0..5).map(|i| (i, i + 1, 10 * (i + 1))).collect();
        assert_eq!(taken, expected);
    }
}
