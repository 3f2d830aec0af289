//! The FürElise release: `dataset/{id:03d}/` folders, each with `motion.pkl` (a dict `left` /
//! `right` of dicts holding `joints`, frames × 21 × 3, Y-up metres, next to `mano_params` and
//! `verts` or `vertices`), `midi.mid` and `metadata.json` (name, composer, piece_id,
//! subject_id); the piano's `piano_meshes/0..87.obj` (Y-up) at the top or beside `dataset/`.
//!
//! Joints go through the same axis change as the meshes (file `(x, y, z)` is the piano-frame
//! `(x, −z, y)`) and the same vertical shift that puts the white key tops at `z = 0`, so that
//! motion and keys stay where the capture put them relative to each other.

use crate::dataset::{ImportMeta, ImportSummary, write_performances};
use crate::{midi, pickle};
use data_schema::dataset::{DataSource, DatasetInfo, PieceId};
use data_schema::mesh::{PianoMesh, from_y_up};
use data_schema::staging::build_dataset;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::{self, Motion};
use data_schema::units::FrameRate;
use data_schema::{DataError, ErrorKind, Joint};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// One piece of the release, read and checked.
struct Piece {
    id: PieceId,
    meta_path: PathBuf,
    title: String,
    composer: String,
    pianist: String,
    joints: [Vec<Vec3>; 2],
    n_frames: usize,
    midi: midi::MidiPerformance,
}

fn bad(path: &Path, message: impl Into<String>) -> DataError {
    DataError::file(path, ErrorKind::Format(message.into()))
}

/// The joints of one hand of a `motion.pkl`, piano frame before the vertical shift.
fn hand_joints(
    motion: &pickle::Value,
    side: &str,
    path: &Path,
) -> Result<(Vec<Vec3>, usize), DataError> {
    let hand = motion.get(side).ok_or_else(|| {
        bad(
            path,
            format!("no `{side}` hand (keys: {})", motion.keys().join(", ")),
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
    let array = joints
        .ndarray()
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
        out.push(from_y_up(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)));
    }
    Ok((out, frames))
}

fn read_piece(folder: &Path) -> Result<Piece, DataError> {
    let meta_path = folder.join("metadata.json");
    let text = std::fs::read_to_string(&meta_path).map_err(|e| DataError::file(&meta_path, e))?;
    let meta: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| bad(&meta_path, e.to_string()).at(data_schema::Location::Line(e.line())))?;
    let field = |name: &str| -> Result<String, DataError> {
        match meta.get(name) {
            Some(serde_json::Value::String(s)) => Ok(s.clone()),
            Some(serde_json::Value::Number(n)) => Ok(n.to_string()),
            _ => Err(bad(&meta_path, format!("`{name}` is missing")).in_field(name)),
        }
    };
    let folder_name = folder
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let id = PieceId::new(&folder_name).map_err(|m| bad(folder, m))?;
    let motion_path = folder.join("motion.pkl");
    let bytes = std::fs::read(&motion_path).map_err(|e| DataError::file(&motion_path, e))?;
    let motion = pickle::load(&bytes).map_err(|m| bad(&motion_path, m))?;
    let (left, nl) = hand_joints(&motion, "left", &motion_path)?;
    let (right, nr) = hand_joints(&motion, "right", &motion_path)?;
    if nl != nr {
        return Err(bad(
            &motion_path,
            format!("the left hand has {nl} frames, the right {nr}"),
        )
        .in_field("joints"));
    }
    Ok(Piece {
        id,
        title: field("name")?,
        composer: field("composer")?,
        pianist: field("subject_id")?,
        meta_path,
        joints: [left, right],
        n_frames: nl,
        midi: midi::read(&folder.join("midi.mid"))?,
    })
}

/// `tipiano import furelise SRC --out DIR`.
pub fn import_furelise(
    src: &Path,
    out: &Path,
    meta: &ImportMeta,
) -> Result<ImportSummary, DataError> {
    let root = src.join("dataset");
    let listing = std::fs::read_dir(&root).map_err(|e| DataError::file(&root, e))?;
    let mut folders: Vec<PathBuf> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    if folders.is_empty() {
        return Err(DataError::invalid(
            &root,
            "no piece folders (expected dataset/001/, …)",
        ));
    }
    let pieces: Vec<Piece> = folders
        .iter()
        .map(|f| read_piece(f))
        .collect::<Result<_, _>>()?;
    let mesh_dir = [src.join("piano_meshes"), root.join("piano_meshes")]
        .into_iter()
        .find(|d| d.is_dir());
    let piano = match &mesh_dir {
        Some(dir) => PianoMesh::read_dir(dir)?,
        None => PianoMesh::standard(),
    };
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
    build_dataset(out, info, |dataset| {
        piano.write_dir(&dataset.piano_dir())?;
        let (mut metas, mut all_notes, mut events) = (Vec::new(), Vec::new(), Vec::new());
        for p in &pieces {
            let shift = Vec3::new(0.0, 0.0, piano.z_shift);
            let hands = p
                .joints
                .clone()
                .map(|h| h.into_iter().map(|v| v + shift).collect::<Vec<_>>());
            let [left, right] = hands;
            let m = Motion::new(Joint::all().collect(), left, right)
                .expect("21 joints per frame, equal frames");
            motion::write(&dataset.motion_path(&p.id), &m)?;
            let midi_path = p.meta_path.with_file_name("midi.mid");
            let bytes = std::fs::read(&midi_path).map_err(|e| DataError::file(&midi_path, e))?;
            data_schema::atomic::write_bytes_atomic(&dataset.midi_path(&p.id), &bytes)?;
            let duration_s = (fps.time_of(p.n_frames as u32) * 1000.0).floor() / 1000.0;
            metas.push(PieceMeta {
                piece_id: p.id.clone(),
                title: p.title.clone(),
                composer: p.composer.clone(),
                period: meta.period,
                difficulty: meta.difficulty,
                pianist_id: p.pianist.clone(),
                duration_s,
                n_frames: p.n_frames as u32,
            });
            all_notes.extend(p.midi.note_rows(&p.id));
            events.extend(p.midi.pedal_rows(&p.id));
        }
        let skipped = pieces
            .iter()
            .map(|p| p.midi.outside_keyboard + p.midi.zero_length)
            .sum();
        write_performances(dataset, &metas, &all_notes, &events, skipped)
    })
}
