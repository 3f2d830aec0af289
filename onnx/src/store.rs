//! Where the networks come from: built into the program, or a folder a user names.
//!
//! The shipped models (`models/` of the repository the program was built from: the networks
//! of Stages 2–4, their cards, the prior they were trained with, and the ArGNN fingering
//! networks, about 7 MB) are compiled
//! into the binary, so that a `tipiano` installed with `cargo install`, copied to another
//! machine or left behind by a removed checkout still runs every stage. Both backends load an
//! ONNX graph from memory, so nothing is unpacked to disk. `--models DIR` (or the
//! `TIPIANO_MODELS` environment variable) chooses a folder of others instead.
//!
//! Every file is checked before use whichever the store: a card must name the network and the
//! stage it is asked for and record the SHA-256 of its ONNX file, which must match
//! ([`crate::graph::Card`]); provenance names models by those hashes, never by a
//! machine's paths ([`ModelStore::provenance`]).

use data_schema::DataError;
use data_schema::input::Cap;
use sha2::Digest;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The environment variable that names a models folder when `--models` does not.
pub const ENV: &str = "TIPIANO_MODELS";

/// How the built-in models are named in messages and reports.
pub const BUILT_IN: &str = "(built-in models)";

/// The files of `models/`, as they were when the program was built.
const SHIPPED: &[(&str, &[u8])] = &[
    ("r1.onnx", include_bytes!("../../models/r1.onnx")),
    ("r1.json", include_bytes!("../../models/r1.json")),
    ("r2.onnx", include_bytes!("../../models/r2.onnx")),
    ("r2.json", include_bytes!("../../models/r2.json")),
    ("wrist.onnx", include_bytes!("../../models/wrist.onnx")),
    ("wrist.json", include_bytes!("../../models/wrist.json")),
    ("pose.onnx", include_bytes!("../../models/pose.onnx")),
    ("pose.json", include_bytes!("../../models/pose.json")),
    (
        "pose_refine.onnx",
        include_bytes!("../../models/pose_refine.onnx"),
    ),
    (
        "pose_refine.json",
        include_bytes!("../../models/pose_refine.json"),
    ),
    (
        "argnn_right_encoder.onnx",
        include_bytes!("../../models/argnn_right_encoder.onnx"),
    ),
    (
        "argnn_right_encoder.json",
        include_bytes!("../../models/argnn_right_encoder.json"),
    ),
    (
        "argnn_right_decoder.onnx",
        include_bytes!("../../models/argnn_right_decoder.onnx"),
    ),
    (
        "argnn_right_decoder.json",
        include_bytes!("../../models/argnn_right_decoder.json"),
    ),
    (
        "argnn_left_encoder.onnx",
        include_bytes!("../../models/argnn_left_encoder.onnx"),
    ),
    (
        "argnn_left_encoder.json",
        include_bytes!("../../models/argnn_left_encoder.json"),
    ),
    (
        "argnn_left_decoder.onnx",
        include_bytes!("../../models/argnn_left_decoder.onnx"),
    ),
    (
        "argnn_left_decoder.json",
        include_bytes!("../../models/argnn_left_decoder.json"),
    ),
    (
        "prior.parquet",
        include_bytes!("../../models/prior.parquet"),
    ),
    ("prior.json", include_bytes!("../../models/prior.json")),
];

/// Every network Tipiano runs, by file stem, with the stage each is: the cascade's, and the
/// ArGNN fingering networks (`fingering`).
pub const NETWORKS: [(&str, &str); 9] = [
    ("r1", "2.1"),
    ("r2", "2.2"),
    ("wrist", "3"),
    ("pose", "4.1"),
    ("pose_refine", "4.2"),
    ("argnn_right_encoder", "fingering"),
    ("argnn_right_decoder", "fingering"),
    ("argnn_left_encoder", "fingering"),
    ("argnn_left_decoder", "fingering"),
];

/// Where the networks (and the prior they were trained with) come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModelStore {
    /// The models built into the program.
    Shipped,
    /// A folder of ONNX files with their cards, and their prior.
    Dir(PathBuf),
}

impl ModelStore {
    /// `dir` where given (`--models`), else the folder [`ENV`] names, else the built-in models.
    pub fn chosen(dir: Option<PathBuf>) -> ModelStore {
        dir.or_else(|| {
            std::env::var_os(ENV)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
        })
        .map_or(ModelStore::Shipped, ModelStore::Dir)
    }

    /// `name` as messages name it: in the folder, or among the built-in models.
    pub fn path(&self, name: &str) -> PathBuf {
        match self {
            ModelStore::Shipped => Path::new(BUILT_IN).join(name),
            ModelStore::Dir(dir) => dir.join(name),
        }
    }

    /// The store as reports name it: [`BUILT_IN`], or the folder.
    pub fn label(&self) -> String {
        match self {
            ModelStore::Shipped => BUILT_IN.to_string(),
            ModelStore::Dir(dir) => dir.display().to_string(),
        }
    }

    /// The bytes of `name`, at most `cap` of them.
    pub fn read(&self, name: &str, cap: Cap) -> Result<Cow<'static, [u8]>, DataError> {
        match self {
            ModelStore::Shipped => SHIPPED
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, bytes)| Cow::Borrowed(*bytes))
                .ok_or_else(|| {
                    DataError::invalid(self.path(name), "not among the built-in models")
                }),
            ModelStore::Dir(dir) => data_schema::input::read(&dir.join(name), cap).map(Cow::Owned),
        }
    }

    /// What a dataset's provenance records of the networks: the SHA-256 of each ONNX file the
    /// store has, by network, and whether they are the built-in ones — never a path, which
    /// says nothing on another machine.
    pub fn provenance(&self) -> Result<serde_json::Value, DataError> {
        let mut hashes = BTreeMap::new();
        for (name, _) in NETWORKS {
            let file = format!("{name}.onnx");
            if self.has(&file) {
                hashes.insert(name.to_string(), sha256(&self.read(&file, ONNX_CAP)?));
            }
        }
        Ok(serde_json::json!({
            "built_in": *self == ModelStore::Shipped,
            "sha256": hashes,
        }))
    }

    /// Whether the store has `name`.
    fn has(&self, name: &str) -> bool {
        match self {
            ModelStore::Shipped => SHIPPED.iter().any(|(n, _)| *n == name),
            ModelStore::Dir(dir) => dir.join(name).is_file(),
        }
    }
}

/// The largest ONNX file loaded: 256 MiB. The shipped networks are under 3 MB each, the
/// paper's full-size ones about 40 MB.
pub const ONNX_CAP: Cap = Cap::mib(256, "an ONNX model");
/// The largest model card read: 4 MiB (a card is about 8 KiB).
pub const CARD_CAP: Cap = Cap::mib(4, "a model card (JSON)");
/// The largest shipped-prior file read from a models folder: 16 MiB (the pair is about 50 KiB).
pub const PRIOR_CAP: Cap = Cap::mib(16, "a prior file");

/// The SHA-256 of `bytes` in lower-case hex, as model cards record it.
pub fn sha256(bytes: &[u8]) -> String {
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The built-in networks' hashes as their cards record them (checked against the files each
/// time one is loaded), for `tipiano --version`.
pub fn shipped_hashes() -> Vec<(&'static str, String)> {
    NETWORKS
        .iter()
        .map(|(name, _)| {
            let card = ModelStore::Shipped
                .read(&format!("{name}.json"), CARD_CAP)
                .ok()
                .and_then(|bytes| serde_json::from_slice::<serde_json::Value>(&bytes).ok());
            let hash = card
                .as_ref()
                .and_then(|c| c.get("sha256"))
                .and_then(|h| h.as_str())
                .unwrap_or("(no hash in its card)")
                .to_string();
            (*name, hash)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_in_card_records_its_file_s_hash_and_stage() {
        for (name, stage) in NETWORKS {
            let onnx = ModelStore::Shipped
                .read(&format!("{name}.onnx"), ONNX_CAP)
                .unwrap();
            let card: serde_json::Value = serde_json::from_slice(
                &ModelStore::Shipped
                    .read(&format!("{name}.json"), CARD_CAP)
                    .unwrap(),
            )
            .unwrap();
            assert_eq!(
                card["sha256"].as_str(),
                Some(sha256(&onnx).as_str()),
                "{name}"
            );
            assert_eq!(card["stage"].as_str(), Some(stage), "{name}");
            assert_eq!(card["model"].as_str(), Some(name));
        }
        let hashes = shipped_hashes();
        assert!(hashes.iter().all(|(_, h)| h.len() == 64), "{hashes:?}");
    }
}
