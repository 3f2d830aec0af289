//! The FürElise release as published:
//!
//! ```text
//! SRC/metadata.json              [{name, composer, piece_id, subject_id}, …] for every piece
//! SRC/piano_meshes/0..87.obj     the piano's keys, Y-up (also found at SRC/dataset/piano_meshes/)
//! SRC/dataset/000/motion.pkl     {left, right}: each {joints: frames × 21 × 3, mano_params,
//!                                verts or vertices}, joints in the piano's Z-up frame
//! SRC/dataset/000/midi.mid       the performance
//! SRC/dataset/000/…              audio.mp3, vis/ (a viewer's files): not read
//! ```
//!
//! Piece ids are the folder names (`000`), matched to the list's `piece_id` zero-padded to
//! three digits; a folder the list lacks, or a listed piece without a folder, is an error
//! naming both. Releases without the top-level list may carry a `metadata.json` in each piece
//! folder instead, which is read then.
//!
//! Axes, as the paper's own tool (PiAnnotate) reads the release: the joints are stored in the
//! Z-up piano frame and kept as they are; only the key meshes are Y-up and turned (a stored
//! `[x, y, z]` is `[x, −z, y]` in the piano frame, [`data_schema::mesh::from_y_up`]). Both then
//! get the same vertical shift that puts the white key tops at `z = 0`
//! ([`PianoMesh::z_shift`]). Before anything is written, every piece's motion must reach its
//! notes' keys ([`crate::plausibility`]), so that a wrong convention is never imported
//! silently again.
//!
//! Pieces are read, checked and written one at a time into the staging folder, and the MANO
//! vertices (most of a 700 MB pickle) are never read ([`pickle::open`]): memory holds one
//! piece's joints.

use crate::dataset::{ImportMeta, ImportSummary, write_performances};
use crate::plausibility::{self, Reach};
use crate::{midi, pickle};
use data_schema::PieceId;
use data_schema::dataset::{DataSource, DatasetInfo};
use data_schema::durable::staging::build_dataset;
use data_schema::mesh::PianoMesh;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::{self, Motion};
use data_schema::units::FrameRate;
use data_schema::{DataError, ErrorKind, Joint, Location};
use glam::Vec3;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to import from a release, beyond where it is.
#[derive(Clone, Debug, Default)]
pub struct FureliseOptions {
    /// Only these pieces (`0`, `005` or `12`: ids as the list numbers them); all when empty.
    pub pieces: Vec<String>,
    /// Import motion that fails the plausibility check anyway.
    pub skip_plausibility: bool,
}

/// A piece as the release's list describes it.
#[derive(Clone, Debug)]
struct Listed {
    /// The folder under `dataset/`.
    folder: PathBuf,
    id: PieceId,
    title: String,
    composer: String,
    pianist: String,
}

fn bad(path: &Path, message: impl Into<String>) -> DataError {
    DataError::file(path, ErrorKind::Format(message.into()))
}

/// The folder name of a listed id: numbers zero-padded to three digits (`5` → `005`).
fn folder_name(id: &str) -> String {
    match id.parse::<u32>() {
        Ok(n) if id.bytes().all(|b| b.is_ascii_digit()) => format!("{n:03}"),
        _ => id.to_string(),
    }
}

/// A text or number field of a metadata entry.
fn text_field(
    entry: &serde_json::Value,
    name: &str,
    path: &Path,
    place: &str,
) -> Result<String, DataError> {
    match entry.get(name) {
        Some(serde_json::Value::String(s)) => Ok(s.clone()),
        Some(serde_json::Value::Number(n)) => Ok(n.to_string()),
        _ => Err(bad(path, format!("{place}: `{name}` is missing")).in_field(name)),
    }
}

fn read_json(path: &Path) -> Result<serde_json::Value, DataError> {
    let text = data_schema::input::read_to_string(path, data_schema::validate::JSON_CAP)?;
    serde_json::from_str(&text).map_err(|e| bad(path, e.to_string()).at(Location::Line(e.line())))
}

/// The piece folders under `dataset/`, by name.
fn piece_folders(root: &Path) -> Result<BTreeMap<String, PathBuf>, DataError> {
    let listing = std::fs::read_dir(root).map_err(|e| DataError::file(root, e))?;
    let mut folders = BTreeMap::new();
    for entry in listing {
        let path = entry.map_err(|e| DataError::file(root, e))?.path();
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        // `piano_meshes/` may sit beside the pieces; hidden folders (`.ipynb_checkpoints`,
        // a sync tool's) are no pieces.
        if path.is_dir() && name != "piano_meshes" && !name.starts_with('.') {
            folders.insert(name, path);
        }
    }
    if folders.is_empty() {
        return Err(DataError::invalid(
            root,
            "no piece folders (expected dataset/000/, …)",
        ));
    }
    Ok(folders)
}

/// Every piece of the release: from the top-level `metadata.json` where there is one, else
/// from each folder's own.
fn list_pieces(src: &Path) -> Result<Vec<Listed>, DataError> {
    let root = src.join("dataset");
    let mut folders = piece_folders(&root)?;
    let list_path = src.join("metadata.json");
    if !list_path.exists() {
        return folders
            .into_iter()
            .map(|(name, folder)| {
                let path = folder.join("metadata.json");
                let entry = read_json(&path)?;
                listed(&entry, &name, folder, &path, "the piece's metadata")
            })
            .collect();
    }
    let list = read_json(&list_path)?;
    let entries = list.as_array().ok_or_else(|| {
        bad(
            &list_path,
            "expected a list of {name, composer, piece_id, subject_id}",
        )
    })?;
    let mut pieces = Vec::with_capacity(entries.len());
    for (i, entry) in entries.iter().enumerate() {
        let place = format!("entry {i}");
        let id = text_field(entry, "piece_id", &list_path, &place)?;
        let name = folder_name(&id);
        let folder = folders.remove(&name).ok_or_else(|| {
            DataError::invalid(
                &list_path,
                format!(
                    "{place} lists piece {id}, but {} is not there",
                    root.join(&name).display()
                ),
            )
            .in_field("piece_id")
        })?;
        pieces.push(listed(entry, &name, folder, &list_path, &place)?);
    }
    if let Some((name, folder)) = folders.into_iter().next() {
        return Err(DataError::invalid(
            &list_path,
            format!(
                "lists no piece {name}, but {} is there (a piece of another release?)",
                folder.display()
            ),
        )
        .in_field("piece_id"));
    }
    pieces.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(pieces)
}

fn listed(
    entry: &serde_json::Value,
    name: &str,
    folder: PathBuf,
    path: &Path,
    place: &str,
) -> Result<Listed, DataError> {
    Ok(Listed {
        id: PieceId::new(name).map_err(|m| bad(&folder, m))?,
        title: text_field(entry, "name", path, place)?,
        composer: text_field(entry, "composer", path, place)?,
        pianist: text_field(entry, "subject_id", path, place)?,
        folder,
    })
}

/// The pieces asked for by `wanted` (all when empty), in id order.
fn select(pieces: Vec<Listed>, wanted: &[String], src: &Path) -> Result<Vec<Listed>, DataError> {
    if wanted.is_empty() {
        return Ok(pieces);
    }
    let names: Vec<String> = wanted.iter().map(|w| folder_name(w.trim())).collect();
    if let Some(missing) = names
        .iter()
        .find(|n| !pieces.iter().any(|p| p.id.as_str() == *n))
    {
        return Err(DataError::invalid(
            src,
            format!("the release has no piece {missing}, which was asked for"),
        )
        .decided_by(data_schema::Setting::Pieces));
    }
    Ok(pieces
        .into_iter()
        .filter(|p| names.iter().any(|n| n == p.id.as_str()))
        .collect())
}

/// The joints of one hand of a `motion.pkl`, as stored (the piano frame before the shift).
fn hand_joints(
    motion: &pickle::Pickle,
    side: &str,
    path: &Path,
) -> Result<(Vec<Vec3>, usize), DataError> {
    let hand = motion.root.get(side).ok_or_else(|| {
        bad(
            path,
            format!("no `{side}` hand (keys: {})", motion.root.keys().join(", ")),
        )
        .in_field(side)
    })?;
    let joints = hand.get("joints").ok_or_else(|| {
        bad(
            path,
            format!(
                "the `{side}` hand has no `joints` (keys: {})",
                hand.keys().join(", ")
            ),
        )
        .in_field(format!("{side}.joints"))
    })?;
    let array = motion
        .ndarray(&joints)
        .map_err(|m| bad(path, m).in_field(format!("{side}.joints")))?;
    if array.shape.len() != 3 || array.shape[1] != Joint::COUNT || array.shape[2] != 3 {
        return Err(bad(
            path,
            format!(
                "`{side}.joints` has shape {:?}, expected frames × 21 × 3",
                array.shape
            ),
        )
        .in_field(format!("{side}.joints")));
    }
    let frames = array.shape[0];
    let mut out = Vec::with_capacity(frames * Joint::COUNT);
    for (i, p) in array.data.chunks_exact(3).enumerate() {
        if !p.iter().all(|v| v.is_finite()) {
            let (frame, joint) = (i / Joint::COUNT, i % Joint::COUNT);
            return Err(bad(
                path,
                format!("`{side}.joints` frame {frame}, joint {joint}: {p:?} is not finite"),
            )
            .in_field(format!("{side}.joints")));
        }
        out.push(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
    }
    Ok((out, frames))
}

/// One piece's motion, shifted like the meshes.
fn read_motion(folder: &Path, z_shift: f32) -> Result<Motion, DataError> {
    let path = folder.join("motion.pkl");
    data_schema::input::check(&path, pickle::CAP)?;
    let pickle = pickle::open(&path).map_err(|m| bad(&path, m))?;
    let (left, nl) = hand_joints(&pickle, "left", &path)?;
    let (right, nr) = hand_joints(&pickle, "right", &path)?;
    if nl != nr {
        return Err(bad(
            &path,
            format!("the left hand has {nl} frames, the right {nr}"),
        )
        .in_field("joints"));
    }
    let shift = Vec3::new(0.0, 0.0, z_shift);
    let [left, right] = [left, right].map(|h| h.into_iter().map(|v| v + shift).collect::<Vec<_>>());
    Ok(
        Motion::new(Joint::all().collect(), left, right)
            .expect("21 joints per frame, equal frames"),
    )
}

/// `tipiano import furelise SRC --out DIR`: the release (or `options.pieces` of it) into a new
/// dataset, one piece at a time; `progress(done, total)` after each piece.
pub fn import_furelise(
    src: &Path,
    out: &Path,
    meta: &ImportMeta,
    options: &FureliseOptions,
    progress: &dyn Fn(usize, usize),
) -> Result<ImportSummary, DataError> {
    let pieces = select(list_pieces(src)?, &options.pieces, src)?;
    // Every piece's period and difficulty before any piece is read.
    for p in &pieces {
        meta.of(&p.id)?;
    }
    let mesh_dir = [
        src.join("piano_meshes"),
        src.join("dataset").join("piano_meshes"),
    ]
    .into_iter()
    .find(|d| d.is_dir());
    let piano = match &mesh_dir {
        Some(dir) => PianoMesh::read_dir(dir)?,
        None => PianoMesh::standard(),
    };
    let keyboard = piano.keyboard();
    let fps = FrameRate::FURELISE;
    let mut info = DatasetInfo::new("furelise import", fps, DataSource::Furelise);
    info.provenance.insert(
        "importer".into(),
        format!("tipiano {}", env!("CARGO_PKG_VERSION")).into(),
    );
    info.provenance
        .insert("source".into(), src.display().to_string().into());
    info.provenance.insert(
        "piano_meshes".into(),
        mesh_dir
            .as_ref()
            .map_or("none (standard keyboard)".to_string(), |d| {
                d.display().to_string()
            })
            .into(),
    );
    info.provenance.insert(
        "plausibility".into(),
        if options.skip_plausibility {
            "skipped (--skip-plausibility)"
        } else {
            "checked"
        }
        .into(),
    );
    build_dataset(out, "tipiano import furelise", info, |dataset| {
        piano.write_dir(&dataset.piano_dir())?;
        let (mut metas, mut all_notes, mut events) = (Vec::new(), Vec::new(), Vec::new());
        let mut skipped = midi::Skipped::default();
        let mut hands = midi::HandCounts::default();
        for (done, p) in pieces.iter().enumerate() {
            let motion = read_motion(&p.folder, piano.z_shift)?;
            let midi_path = p.folder.join("midi.mid");
            let performance = midi::read(&midi_path)?;
            let notes = performance.note_rows(&p.id);
            let reach: Reach = plausibility::reach(&motion, &notes, &keyboard, fps);
            if let Some(problem) = reach.problem().filter(|_| !options.skip_plausibility) {
                return Err(DataError::invalid(p.folder.join("motion.pkl"), problem)
                    .decided_by(data_schema::Setting::SkipPlausibility));
            }
            motion::write(&dataset.motion_path(&p.id), &motion)?;
            let bytes = data_schema::input::read(&midi_path, midi::CAP)?;
            data_schema::durable::atomic::write_bytes_atomic(&dataset.midi_path(&p.id), &bytes)?;
            let (period, difficulty) = meta.of(&p.id)?;
            let n_frames = motion.n_frames() as u32;
            metas.push(PieceMeta {
                piece_id: p.id.clone(),
                title: p.title.clone(),
                composer: p.composer.clone(),
                period,
                difficulty,
                pianist_id: p.pianist.clone(),
                duration_s: (fps.time_of(n_frames) * 1000.0).floor() / 1000.0,
                n_frames,
            });
            all_notes.extend(notes);
            events.extend(performance.pedal_rows(&p.id));
            skipped.add(performance.skipped);
            hands.add(performance.hand_counts());
            progress(done + 1, pieces.len());
        }
        write_performances(dataset, &metas, &all_notes, &events, skipped, hands)
    })
}
