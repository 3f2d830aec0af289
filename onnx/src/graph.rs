//! An ONNX graph of a model store, opened only once its card vouches for it: the card must name
//! the network and the stage asked for ([`crate::store::NETWORKS`]) and record the SHA-256 of
//! the file, which must match; then the file passes [`crate::preflight`] and becomes a session.
//! What a card says of tensors is each user's to check (the cascade's windows, ArGNN's notes).

use crate::backend::{Backend, environment};
use crate::store::{CARD_CAP, ModelStore, NETWORKS, ONNX_CAP, sha256};
use data_schema::DataError;
use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use serde::Deserialize;
use std::borrow::Cow;
use std::path::PathBuf;

/// What every card says of its file.
#[derive(Deserialize)]
struct Head {
    model: String,
    #[serde(default)]
    stage: Option<String>,
    #[serde(default)]
    sha256: Option<String>,
}

/// The card of network `name`, checked to be its card ([`Card::read`]).
pub struct Card {
    /// The network's file stem (`r1`, `argnn_right_encoder`).
    pub name: String,
    /// Where the card is, for messages.
    pub path: PathBuf,
    /// Its text, for the user to read the rest of it.
    pub bytes: Cow<'static, [u8]>,
    sha256: Option<String>,
}

impl Card {
    /// Reads `<name>.json` of `store`, refusing a card of another network or stage.
    pub fn read(store: &ModelStore, name: &str) -> Result<Card, DataError> {
        let path = store.path(&format!("{name}.json"));
        let bytes = store.read(&format!("{name}.json"), CARD_CAP)?;
        let head: Head = serde_json::from_slice(&bytes)
            .map_err(|e| DataError::invalid(&path, format!("not a model card: {e}")))?;
        let stage = NETWORKS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, stage)| *stage)
            .ok_or_else(|| {
                DataError::invalid(&path, format!("no network of Tipiano is called {name}"))
            })?;
        if head.model != name || head.stage.as_deref() != Some(stage) {
            return Err(DataError::invalid(
                &path,
                format!(
                    "is the card of {} (stage {}), where network {name} (stage {stage}) is asked for",
                    head.model,
                    head.stage.as_deref().unwrap_or("not given")
                ),
            )
            .in_field("model"));
        }
        Ok(Card {
            name: name.to_string(),
            path,
            bytes,
            sha256: head.sha256,
        })
    }

    /// The card's ONNX file as a session on `backend`: refused unless its SHA-256 is the one
    /// the card records, and unless it passes [`crate::preflight`].
    pub fn open(&self, store: &ModelStore, backend: Backend) -> Result<Session, DataError> {
        let file = format!("{}.onnx", self.name);
        let path = store.path(&file);
        let bytes = store.read(&file, ONNX_CAP)?;
        let actual = sha256(&bytes);
        match self.sha256.as_deref() {
            Some(kept) if kept.eq_ignore_ascii_case(&actual) => {}
            kept => {
                return Err(DataError::invalid(
                    &path,
                    format!(
                        "is not the file its card {} describes: the card records SHA-256 {}, the \
                         file's is {actual} (changed or damaged since it was made; export it \
                         again, or restore it)",
                        self.path.display(),
                        kept.unwrap_or("none")
                    ),
                ));
            }
        }
        crate::preflight::check(&bytes, backend).map_err(|m| DataError::invalid(&path, m))?;
        let env = environment(backend)?;
        let not_loaded =
            |e: ort::Error| DataError::invalid(&path, format!("not a usable ONNX model: {e}"));
        Session::builder(env)
            .map_err(not_loaded)?
            .with_optimization_level(GraphOptimizationLevel::Level3)
            .map_err(|e| not_loaded(e.into()))?
            .commit_from_memory(&bytes)
            .map_err(not_loaded)
    }
}
