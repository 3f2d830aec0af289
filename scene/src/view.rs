//! `tipiano view`: one piece as a self-contained web page. The page holds three.js (vendored
//! from the npm registry, `scene/vendor/three/`, as data: modules of an import map), the viewer
//! (`viewer/viewer.js`) and the piece's data as JSON: the keys' boxes, the notes with their
//! fingering, and each motion's joints frame by frame as little-endian int16 in units of
//! [`UNIT_M`], base64. Nothing is fetched when it is viewed, so it opens from a file, a mail or
//! a review folder.
//!
//! Size: 2.1 MB of three.js, then about 340 bytes per frame and motion (42 joints × 3 × 2 bytes,
//! base64): 3.3 MB for a minute of two-handed motion at 59.94 fps; 6.1 MB measured for Für Elise
//! (156 s, 1040 notes).

use base64::Engine;
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::tables::fingering::{self, Choice};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::Motion;
use data_schema::tables::notes;
use data_schema::{DataError, Hand};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The motion's unit in the page: 0.1 mm, so that int16 spans ±3.2 m around the keyboard's
/// origin, far beyond any hand over it, at a precision no eye can see.
pub const UNIT_M: f32 = 1e-4;

/// What the page writes for a joint with no position in a frame; the viewer holds it where it
/// last was.
const MISSING: i16 = i16::MIN;

const PAGE: &str = include_str!("viewer/page.html");
const VIEWER: &str = include_str!("viewer/viewer.js");
const THREE_CORE: &str = include_str!("../vendor/three/three.core.js");
const THREE_MODULE: &str = include_str!("../vendor/three/three.module.js");
const ORBIT_CONTROLS: &str = include_str!("../vendor/three/OrbitControls.js");
/// How three.js's module build names its core, renamed to a bare specifier the import map can
/// point at (a relative one cannot be resolved from a data: module).
const CORE_IMPORT: &str = "from './three.core.js'";

/// What a page holds.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PageSummary {
    /// The file.
    pub out: PathBuf,
    /// The piece.
    pub piece: String,
    /// Each motion shown.
    pub motions: Vec<String>,
    /// Frames of the longest motion.
    pub frames: usize,
    /// Notes on the keys.
    pub notes: usize,
    /// Joint positions outside the page's range (±3.2 m), written as missing.
    pub out_of_range: usize,
    /// Moments marked on the time bar, over the motions.
    pub flags: usize,
    /// Bytes written.
    pub bytes: usize,
}

#[derive(serde::Serialize)]
struct PageKey {
    name: String,
    black: bool,
    x: [f32; 2],
    y: [f32; 2],
    top: f32,
    travel: f32,
}

#[derive(serde::Serialize)]
struct PageMotion {
    label: String,
    frames: usize,
    joints: Vec<usize>,
    scale: f32,
    data: String,
    flags: Vec<Flag>,
}

/// A moment of a motion the page marks on its time bar (a click there jumps to it): what
/// `metrics validity` flags, as the caller found it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Flag {
    /// Seconds from the start of the piece.
    pub time_s: f64,
    /// What is wrong then, in words.
    pub what: String,
}

#[derive(serde::Serialize)]
struct PageData<'p> {
    piece: String,
    frame_s: f64,
    duration_s: f64,
    keys: &'p [PageKey],
    /// `[key index, onset s, offset s, fingering code]`.
    notes: &'p [(usize, f64, f64, u8)],
    motions: Vec<PageMotion>,
}

/// What every page of one dataset shares, read once however many pages are written (a review
/// queue writes one per queued piece): the pieces, the keys, each piece's notes with their
/// fingering, and the import map with three.js.
pub struct Pages<'d> {
    dataset: &'d Dataset,
    pieces: Vec<PieceMeta>,
    keys: Vec<PageKey>,
    /// By piece: `[key index, onset s, offset s, fingering code]`.
    notes: HashMap<PieceId, Vec<(usize, f64, f64, u8)>>,
    import_map: String,
}

impl<'d> Pages<'d> {
    /// Reads what the pages of `dataset` share; the notes are lit by the hand `fingering` gives
    /// them.
    pub fn read(dataset: &'d Dataset, fingering: Choice) -> Result<Pages<'d>, DataError> {
        let keys = dataset
            .piano()?
            .keyboard()
            .keys()
            .iter()
            .map(|shape| {
                let (min, max) = shape.outline.bounds();
                PageKey {
                    name: shape.key.name(),
                    black: shape.key.is_black(),
                    x: [min.x, max.x],
                    y: [min.y, max.y],
                    top: shape.top_z,
                    travel: shape.travel,
                }
            })
            .collect();
        let codes = fingering::required(dataset, fingering)?;
        let mut notes: HashMap<PieceId, Vec<(usize, f64, f64, u8)>> = HashMap::new();
        for n in notes::read(&dataset.notes_path())? {
            let code = codes.get(&n.piece_id, n.note_id).map_or(0, |c| c.get());
            notes
                .entry(n.piece_id)
                .or_default()
                .push((n.key.index(), n.onset_s, n.offset_s, code));
        }
        Ok(Pages {
            dataset,
            pieces: dataset.pieces(None)?,
            keys,
            notes,
            import_map: import_map(),
        })
    }

    /// Writes `piece` with each of `motions` (one or two) as a page at `out`, atomically; each
    /// motion's `flags` (where given: one list per motion) marked on the time bar.
    pub fn write(
        &self,
        piece: &PieceId,
        motions: &[MotionSource],
        flags: &[Vec<Flag>],
        out: &Path,
    ) -> Result<PageSummary, DataError> {
        let (html, mut summary) = self.page(piece, motions, flags, out)?;
        data_schema::durable::atomic::write_bytes_atomic(out, html.as_bytes())?;
        summary.out = out.to_path_buf();
        Ok(summary)
    }

    /// The page [`Pages::write`] would write, as text (`annot serve` sends it); `named` is
    /// where errors say it was for.
    pub fn html(
        &self,
        piece: &PieceId,
        motions: &[MotionSource],
        named: &Path,
    ) -> Result<String, DataError> {
        Ok(self.page(piece, motions, &[], named)?.0)
    }

    /// The page's text and what it holds (`out` left empty for the caller).
    fn page(
        &self,
        piece: &PieceId,
        motions: &[MotionSource],
        flags: &[Vec<Flag>],
        out: &Path,
    ) -> Result<(String, PageSummary), DataError> {
        crate::one_or_two(motions, out)?;
        let dataset = self.dataset;
        let meta = crate::find_piece(dataset, &self.pieces, piece)?;
        let mut out_of_range = 0;
        let mut shown = Vec::new();
        for (k, source) in motions.iter().enumerate() {
            let m = dataset.read_whole_motion(source, meta)?;
            let (data, outside) = encode(&m);
            out_of_range += outside;
            shown.push(PageMotion {
                label: source.label(),
                frames: m.n_frames(),
                joints: m.joints().iter().map(|j| j.index()).collect(),
                scale: UNIT_M,
                data,
                flags: flags.get(k).cloned().unwrap_or_default(),
            });
        }
        let fps = dataset.info().fps;
        let data = PageData {
            piece: piece.to_string(),
            frame_s: f64::from(fps.den) / f64::from(fps.num),
            duration_s: meta.duration_s,
            keys: &self.keys,
            notes: self.notes.get(piece).map(Vec::as_slice).unwrap_or_default(),
            motions: shown,
        };
        let json = serde_json::to_string(&data).expect("plain data serialises");
        // Inside a <script> element no `</script` may appear: `<` escaped is the same JSON.
        let json = json.replace('<', "\\u003c");
        let html = PAGE
            .replace("{{TITLE}}", &format!("{piece} — tipiano view"))
            .replace("{{IMPORTMAP}}", &self.import_map)
            .replace("{{VIEWER}}", VIEWER)
            .replace("{{DATA}}", &json);
        let summary = PageSummary {
            out: std::path::PathBuf::new(),
            piece: piece.to_string(),
            motions: data.motions.iter().map(|m| m.label.clone()).collect(),
            frames: data.motions.iter().map(|m| m.frames).max().unwrap_or(0),
            notes: data.notes.len(),
            out_of_range,
            flags: data.motions.iter().map(|m| m.flags.len()).sum(),
            bytes: html.len(),
        };
        Ok((html, summary))
    }
}

/// The import map: `three`, its core, and the orbit controls, each a data: module.
fn import_map() -> String {
    assert_eq!(
        THREE_MODULE.matches(CORE_IMPORT).count(),
        2,
        "three.module.js imports its core as this version did: check scene/js/vendor.sh's copy"
    );
    let module = THREE_MODULE.replace(CORE_IMPORT, "from 'three-core'");
    let data = |js: &str| {
        format!(
            "data:text/javascript;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(js)
        )
    };
    serde_json::json!({
        "imports": {
            "three": data(&module),
            "three-core": data(THREE_CORE),
            "three/addons/controls/OrbitControls.js": data(ORBIT_CONTROLS),
        }
    })
    .to_string()
}

/// The motion frame by frame, left hand then right, its joints in order, as int16 of
/// [`UNIT_M`], base64; and how many positions lay beyond int16's range (written missing).
fn encode(m: &Motion) -> (String, usize) {
    let mut bytes = Vec::with_capacity(m.n_frames() * 2 * m.joints().len() * 6);
    let mut outside = 0;
    for t in 0..m.n_frames() {
        for hand in Hand::BOTH {
            for p in m.frame(hand, t) {
                let units = p.to_array().map(|v| (v / UNIT_M).round());
                let fits = p.is_finite() && !crate::is_far(*p);
                outside += usize::from(crate::is_far(*p));
                for u in units {
                    let value = if fits { u as i16 } else { MISSING };
                    bytes.extend_from_slice(&value.to_le_bytes());
                }
            }
        }
    }
    (
        base64::engine::general_purpose::STANDARD.encode(bytes),
        outside,
    )
}
