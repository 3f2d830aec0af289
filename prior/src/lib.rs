//! The position prior: where each fingertip is when it presses each key, learned from the
//! captured motion of the training split only.
//!
//! The paper's central claim rests on it: statistics over many noisy frames locate a pressing
//! fingertip better than any single captured frame. Per (hand, finger, key) the prior keeps
//! mean, standard deviation and quartiles per axis ([`data_schema::tables::prior`]); entries
//! with too few frames are interpolated from same-colour keys of the same finger, never left
//! empty. Beside them, per hand: how high non-pressing fingers hover, where they sit relative
//! to a pressing finger, and where the wrist sits relative to the pressing fingertips in 8
//! regions of the keyboard ([`HandPrior`], in `prior.json`).
#![deny(missing_docs)]

pub mod build;
pub mod heatmap;

use data_schema::tables::prior::PriorEntry;
use data_schema::{DataError, Finger, Hand, Key};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The largest `prior.json` read: 16 MiB (a real one is about 10 KiB).
pub const JSON_CAP: data_schema::input::Cap =
    data_schema::input::Cap::mib(16, "a prior description (prior.json)");

/// The 8 keyboard regions of the wrist prior, key index ranges `[lo, hi)`.
pub const REGIONS: [(u8, u8); 8] = [
    (0, 15),
    (15, 25),
    (25, 35),
    (35, 45),
    (45, 55),
    (55, 65),
    (65, 75),
    (75, 88),
];

/// The region of a (fractional) key position.
pub fn region_of(key: f32) -> usize {
    REGIONS
        .iter()
        .position(|&(_, hi)| key < f32::from(hi))
        .unwrap_or(REGIONS.len() - 1)
}

/// The wrist relative to the centroid of the pressing fingertips in one region.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WristRegion {
    /// Frames averaged.
    pub n: u64,
    /// Mean of wrist − centroid, metres (zero when `n` is 0).
    pub offset: [f32; 3],
}

/// What the prior knows of one hand besides the fingertip entries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandPrior {
    /// Median height of non-pressing fingertips above the white-key tops while the hand
    /// presses something, metres.
    pub hover_z: f32,
    /// `lateral[g][f]`: mean position of finger `f`'s tip relative to finger `g`'s while `g`
    /// presses and `f` does not, metres (thumb = 0). The diagonal is zero.
    pub lateral: [[[f32; 3]; 5]; 5],
    /// Per region of [`REGIONS`].
    pub wrist: [WristRegion; 8],
}

/// Where a prior came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PriorInfo {
    /// The fingering read (`best`, `truth`, …).
    pub fingering: String,
    /// Entries with fewer frames are interpolated.
    pub min_count: u32,
    /// The pieces it was built from.
    pub pieces: Vec<String>,
    /// Whether pieces outside the training split were allowed in.
    pub leakage: bool,
}

/// The per-hand part, stored as `prior.json` beside `prior.parquet`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorExtras {
    /// Provenance.
    pub info: PriorInfo,
    /// Left, right.
    pub hands: [HandPrior; 2],
    /// The fingerprint of the `prior.parquet` this was written with
    /// ([`data_schema::tables::prior::fingerprint`]); set by [`Prior::write`], checked by
    /// [`Prior::read`]. Absent in descriptions from before it was kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<String>,
}

/// A complete prior.
#[derive(Clone, Debug, PartialEq)]
pub struct Prior {
    /// All 880 entries in [`data_schema::tables::prior::index`] order.
    pub entries: Vec<PriorEntry>,
    /// Per hand.
    pub extras: PriorExtras,
}

impl Prior {
    /// The entry of (hand, finger, key).
    pub fn entry(&self, hand: Hand, finger: Finger, key: Key) -> &PriorEntry {
        &self.entries[data_schema::tables::prior::index(hand, finger, key)]
    }

    /// The per-hand part.
    pub fn hand(&self, hand: Hand) -> &HandPrior {
        &self.extras.hands[hand.index()]
    }

    /// `prior.json` beside `prior.parquet`.
    pub fn extras_path(parquet: &Path) -> std::path::PathBuf {
        parquet.with_extension("json")
    }

    /// Writes `prior.parquet` and `prior.json` (with the table's fingerprint), replacing both
    /// together ([`data_schema::durable::paired`]): whoever stops the build at any instant leaves the
    /// old pair or the new one. The fingerprint still guards against a pair mixed by hand.
    pub fn write(&self, parquet: &Path) -> Result<(), DataError> {
        use data_schema::tables::prior;
        let (Some(dir), Some(name)) = (parquet.parent(), parquet.file_name()) else {
            return Err(DataError::invalid(parquet, "is not a file's path"));
        };
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        data_schema::durable::paired::replace(dir, |staging| {
            let staged = staging.join(name);
            prior::write(&staged, &self.entries)?;
            let extras = PriorExtras {
                table: Some(prior::fingerprint(&staged)?),
                ..self.extras.clone()
            };
            let json = serde_json::to_string_pretty(&extras).expect("the prior serialises");
            data_schema::durable::atomic::write_bytes_atomic(
                &Prior::extras_path(&staged),
                json.as_bytes(),
            )
        })
    }

    /// Reads both files, first finishing a build that was stopped after its commit
    /// ([`data_schema::durable::paired::settle`]) — or, where the dataset cannot be written, reading
    /// that build's files where they wait ([`data_schema::durable::paired::current`]).
    pub fn read(parquet: &Path) -> Result<Prior, DataError> {
        let (parquet, json) = match (parquet.parent(), parquet.file_name()) {
            (Some(dir), Some(name)) if !dir.as_os_str().is_empty() => {
                let json = Prior::extras_path(Path::new(name));
                (
                    data_schema::durable::paired::current(dir, &name.to_string_lossy())?,
                    data_schema::durable::paired::current(dir, &json.to_string_lossy())?,
                )
            }
            _ => (parquet.to_path_buf(), Prior::extras_path(parquet)),
        };
        if !parquet.exists() {
            return Err(DataError::missing(
                &parquet,
                data_schema::Missing::Prior,
                "no prior has been built for this dataset",
            ));
        }
        let entries = data_schema::tables::prior::read(&parquet)?;
        let text = data_schema::input::read_to_string(&json, JSON_CAP)?;
        Prior::described(&parquet, &json, entries, &text, || {
            data_schema::tables::prior::fingerprint(&parquet)
        })
    }

    /// A prior from the bytes of its two files (the one built into the program); `parquet`
    /// names them in errors, its `.json` twin the description.
    pub fn from_bytes(
        parquet: &Path,
        table: &[u8],
        description: &[u8],
    ) -> Result<Prior, DataError> {
        let json = Prior::extras_path(parquet);
        let entries = data_schema::tables::prior::read_bytes(parquet, table)?;
        let text = std::str::from_utf8(description)
            .map_err(|e| DataError::invalid(&json, format!("not UTF-8 text: {e}")))?;
        Prior::described(parquet, &json, entries, text, || {
            Ok(data_schema::tables::prior::fingerprint_of(table))
        })
    }

    /// `entries` with the description `text` of the file `json`, checked to belong to the
    /// table `parquet` whose fingerprint `actual` gives.
    fn described(
        parquet: &Path,
        json: &Path,
        entries: Vec<PriorEntry>,
        text: &str,
        actual: impl FnOnce() -> Result<String, DataError>,
    ) -> Result<Prior, DataError> {
        let not_one = |e: serde_json::Error| {
            DataError::invalid(json, format!("not a prior description: {e}"))
        };
        let description: serde_json::Value = serde_json::from_str(text).map_err(not_one)?;
        data_schema::tables::prior::check_pair_with(parquet, json, &description, actual)?;
        let extras = serde_json::from_value(description).map_err(not_one)?;
        Ok(Prior { entries, extras })
    }

    /// Entries measured from at least `min_count` frames, and the mean standard deviation per
    /// axis over them (metres).
    pub fn coverage(&self) -> (usize, Vec3) {
        let measured: Vec<&PriorEntry> = self
            .entries
            .iter()
            .filter(|e| e.basis == data_schema::tables::prior::Basis::Measured)
            .collect();
        let mean = measured.iter().map(|e| e.std()).sum::<Vec3>() / measured.len().max(1) as f32;
        (measured.len(), mean)
    }
}

/// `v` as a glam vector.
pub fn vec3(v: [f32; 3]) -> Vec3 {
    Vec3::from_array(v)
}

/// The paper's figures for the FürElise prior, printed beside ours: entries measured from at
/// least 10 frames, and the mean σ per axis (mm).
pub const PAPER: PaperFigures = PaperFigures {
    measured: 735,
    sigma_mm: [16.3, 11.4, 7.7],
};

/// Coverage and spread figures of a prior.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PaperFigures {
    /// Entries measured from enough frames (of 880).
    pub measured: usize,
    /// Mean σ of those entries per axis, mm.
    pub sigma_mm: [f32; 3],
}

/// What `prior build` and `prior show` report.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Entries (880).
    pub entries: usize,
    /// Hover height of each hand (left, right), mm.
    pub hover_mm: Vec<f32>,
    /// Provenance.
    pub info: PriorInfo,
    /// Entries interpolated from neighbouring keys.
    pub interpolated: usize,
    /// Entries measured from enough frames.
    pub measured: usize,
    /// The paper's figures.
    pub paper: PaperFigures,
    /// How long the build took, when this is a build.
    pub seconds: Option<f64>,
    /// Mean σ of the measured entries per axis, mm.
    pub sigma_mm: [f32; 3],
}

impl Prior {
    /// Coverage, spread and provenance; `seconds` of the build when there was one.
    pub fn summary(&self, seconds: Option<f64>) -> Summary {
        let (measured, sigma) = self.coverage();
        Summary {
            entries: self.entries.len(),
            hover_mm: self
                .extras
                .hands
                .iter()
                .map(|h| data_schema::units::m_to_mm(h.hover_z))
                .collect(),
            info: self.extras.info.clone(),
            interpolated: self
                .entries
                .iter()
                .filter(|e| e.basis == data_schema::tables::prior::Basis::Interpolated)
                .count(),
            measured,
            paper: PAPER,
            seconds,
            sigma_mm: sigma.to_array().map(data_schema::units::m_to_mm),
        }
    }
}
