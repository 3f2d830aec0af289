//! Review queues: the doubtful notes, most likely wrong first, written as a review file with a
//! picture per note.

use crate::audit;
use crate::picture;
use crate::review_file::{COLUMNS, Identity, clock, confidence, short, to_cell};
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::durable::atomic::write_atomic;
use data_schema::durable::lock::{Access, WriteLock};
use data_schema::durable::output::{Output, claim};
use data_schema::keyboard::Keyboard;
use data_schema::tables::fingering::{self, NoteFingering, ReviewPass, ReviewState};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::notes::{self, Note};
use data_schema::{DataError, FingeringCode, Joint};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// What goes into a queue.
#[derive(Clone, Debug)]
pub struct QueueOptions {
    /// The pass the queue is for: notes already decided in it are left out.
    pub pass: ReviewPass,
    /// Notes proposed with confidence below this.
    pub below: f64,
    /// At most this many rows.
    pub max: Option<usize>,
    /// Only these pieces (all when empty).
    pub pieces: Vec<PieceId>,
    /// Also a viewer page per queued piece among the pictures, and an index linking each
    /// queued note to its moment in the page ([`crate::views`]).
    pub views: bool,
}

/// One queued note.
#[derive(Clone, Debug)]
pub struct QueuedNote {
    /// The note.
    pub note: Note,
    /// Its row in `fingering.parquet`.
    pub fingering: NoteFingering,
    /// Previous and next proposal in the same hand.
    pub neighbours: [Option<FingeringCode>; 2],
    /// The notes sounding near it ([`AROUND_S`], at most [`AROUND_MAX`], nearest in time
    /// first) with their fingers, for its picture.
    pub around: Vec<(Note, FingeringCode)>,
}

/// How far from a queued note's onset its picture shows other notes, seconds.
pub const AROUND_S: f64 = 1.0;
/// At most this many of them.
pub const AROUND_MAX: usize = 8;

/// A queue and the fingering table it was chosen from (written back, with the queued notes
/// marked, by [`write`]).
#[derive(Clone, Debug)]
pub struct Queue {
    /// The notes, in queue order.
    pub notes: Vec<QueuedNote>,
    /// All of `fingering.parquet` as read.
    rows: Vec<NoteFingering>,
}

/// The notes to queue: automatic proposals below the confidence threshold and, in passes
/// r2 and r3, notes whose reviewers disagree; conflicts first, then highest expected error
/// (1 − confidence); ties by piece, note. `decided` holds the notes with a decision in the pass
/// already (from the audit log), left out; `first` notes to put before all others in its
/// order, whatever their state (`annot serve`: the ones its reviewer decided, so that the app
/// shows them done).
pub fn select(
    dataset: &Dataset,
    options: &QueueOptions,
    decided: &HashSet<(PieceId, u32)>,
    first: &[(PieceId, u32)],
) -> Result<Queue, DataError> {
    let first: HashMap<&(PieceId, u32), usize> =
        first.iter().enumerate().map(|(i, n)| (n, i)).collect();
    let path = dataset.fingering_path();
    if !path.exists() {
        return Err(DataError::missing(
            &path,
            data_schema::Missing::Fingering,
            "no fingering.parquet: nothing has been extracted yet",
        ));
    }
    let rows = fingering::read(&path)?;
    let by_note: HashMap<(PieceId, u32), &NoteFingering> = rows
        .iter()
        .map(|r| ((r.piece_id.clone(), r.note_id), r))
        .collect();
    let wanted: HashSet<&PieceId> = options.pieces.iter().collect();
    let mut by_piece: HashMap<PieceId, Vec<Note>> = HashMap::new();
    for n in notes::read(&dataset.notes_path())? {
        if wanted.is_empty() || wanted.contains(&n.piece_id) {
            by_piece.entry(n.piece_id.clone()).or_default().push(n);
        }
    }
    let mut queued = Vec::new();
    for (piece, mut list) in by_piece {
        list.sort_by(|a, b| {
            a.onset_s
                .total_cmp(&b.onset_s)
                .then(a.note_id.cmp(&b.note_id))
        });
        let codes: Vec<Option<&NoteFingering>> = list
            .iter()
            .map(|n| by_note.get(&(piece.clone(), n.note_id)).copied())
            .collect();
        for (i, note) in list.iter().enumerate() {
            let Some(f) = codes[i] else { continue };
            let automatic = f.source.is_automatic();
            // A proposal of no finger (code 0) has nothing for a reviewer to check against.
            let doubtful = automatic && f.code.get() > 0 && f64::from(f.confidence) < options.below;
            let disputed = options.pass != ReviewPass::R1
                && f.review == ReviewState::Conflict
                && f.code.get() > 0;
            let id = (piece.clone(), note.note_id);
            let rank = first.get(&id).copied();
            if rank.is_none() && (!(doubtful || disputed) || decided.contains(&id)) {
                continue;
            }
            let hand = f.code.hand();
            let same_hand = |r: &&Option<&NoteFingering>| {
                r.is_some_and(|r| r.code.hand() == hand && hand.is_some())
            };
            let prev = codes[..i]
                .iter()
                .rev()
                .find(same_hand)
                .and_then(|r| r.map(|r| r.code));
            let next = codes[i + 1..]
                .iter()
                .find(same_hand)
                .and_then(|r| r.map(|r| r.code));
            // The list is in onset order: the window by two binary searches.
            let lo = list.partition_point(|n| n.onset_s < note.onset_s - AROUND_S);
            let hi = list.partition_point(|n| n.onset_s <= note.onset_s + AROUND_S);
            let mut around: Vec<(Note, FingeringCode)> = (lo..hi)
                .filter(|&j| j != i)
                .filter_map(|j| {
                    let code = codes[j].filter(|c| c.code.get() > 0)?.code;
                    Some((list[j].clone(), code))
                })
                .collect();
            around.sort_by(|a, b| {
                (a.0.onset_s - note.onset_s)
                    .abs()
                    .total_cmp(&(b.0.onset_s - note.onset_s).abs())
            });
            around.truncate(AROUND_MAX);
            queued.push((
                rank,
                QueuedNote {
                    note: note.clone(),
                    fingering: f.clone(),
                    neighbours: [prev, next],
                    around,
                },
            ));
        }
    }
    // `first` in its order; then conflicts (reviewers already disagree), then the least
    // confident proposals.
    let priority = |q: &QueuedNote| match q.fingering.review {
        ReviewState::Conflict => -1.0,
        _ => q.fingering.confidence,
    };
    queued.sort_by(|(ra, a), (rb, b)| {
        rb.is_some()
            .cmp(&ra.is_some())
            .then(ra.cmp(rb))
            .then_with(|| priority(a).total_cmp(&priority(b)))
            .then_with(|| a.note.piece_id.cmp(&b.note.piece_id))
            .then(a.note.note_id.cmp(&b.note.note_id))
    });
    let mut queued: Vec<QueuedNote> = queued.into_iter().map(|(_, q)| q).collect();
    if let Some(max) = options.max {
        queued.truncate(max);
    }
    Ok(Queue {
        notes: queued,
        rows,
    })
}

/// What `annot queue` wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct QueueReport {
    /// Notes queued.
    pub notes: usize,
    /// The review file.
    pub file: PathBuf,
    /// Its pictures.
    pub pictures: PathBuf,
    /// With [`QueueOptions::views`]: the pages written.
    pub views: Option<crate::views::ViewsSummary>,
    /// Whether the queued notes were marked `queued` in `fingering.parquet`: not on a dataset
    /// this user cannot write (the review file is written all the same).
    pub marked_queued: bool,
}

/// Chooses the notes to review in `options.pass` ([`select`], leaving out the notes the audit
/// log says were decided in that pass) and writes the review file `out` with its pictures
/// ([`write`]).
pub fn queue(
    dataset: &Dataset,
    access: &Access,
    options: &QueueOptions,
    out: &Path,
) -> Result<QueueReport, DataError> {
    let log = match access {
        Access::Write(lock) => audit::recover(dataset, lock)?,
        Access::Read(lock) => audit::committed(dataset, lock)?,
    };
    let decided = log.decided_in(options.pass);
    let queue = select(dataset, options, &decided, &[])?;
    let views = write(
        dataset,
        access.write(),
        &dataset.pieces(None)?,
        &queue,
        options.views,
        out,
    )?;
    Ok(QueueReport {
        notes: queue.notes.len(),
        file: out.to_path_buf(),
        pictures: pictures_dir(out),
        views,
        marked_queued: access.write().is_some(),
    })
}

/// Where the pictures of a review file go: `<file stem>_pictures/` beside it.
pub fn pictures_dir(csv: &Path) -> PathBuf {
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "queue".into());
    csv.with_file_name(format!("{stem}_pictures"))
}

/// Writes the review file `out` (refusing to replace an existing one: it may hold a
/// reviewer's work), a picture per row (with `views`, a page per piece and their index), and,
/// holding the write `lock`, marks the queued notes `queued` in `fingering.parquet`. All of it
/// or, on any error, none: the pictures are drawn in a staging folder first, and what was put
/// in place is taken away again if a later step fails, so that the next `queue` does not find
/// a review file of a queue that never was.
pub fn write(
    dataset: &Dataset,
    lock: Option<&WriteLock>,
    pieces: &[PieceMeta],
    queue: &Queue,
    views: bool,
    out: &Path,
) -> Result<Option<crate::views::ViewsSummary>, DataError> {
    let command = "tipiano annot queue";
    let _file = claim(out, Output::NewFile, false, command)?;
    let pictures = pictures_dir(out);
    // Its pictures may join those of another queue of the same name.
    let _pictures = claim(&pictures, Output::Folder, true, command)?;
    let staging = data_schema::durable::staging::folder_beside(&pictures, ".tipiano-staging-")?;
    draw_pictures(dataset, pieces, queue, staging.path())?;
    let views = if views {
        Some(crate::views::write(dataset, queue, staging.path())?)
    } else {
        None
    };
    let published = publish_pictures(&staging, &pictures)?;
    let written = write_review_file(queue, &pictures, out).and_then(|()| match lock {
        Some(_) => mark_queued(dataset, queue).inspect_err(|_| {
            let _ = std::fs::remove_file(out);
        }),
        None => Ok(()),
    });
    if written.is_err() {
        published.undo();
    }
    written.map(|()| views)
}

/// Draws the picture of every queued note into `dir`.
fn draw_pictures(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    queue: &Queue,
    dir: &Path,
) -> Result<(), DataError> {
    let keyboard = Keyboard::standard();
    let meta: HashMap<&PieceId, &PieceMeta> = pieces.iter().map(|p| (&p.piece_id, p)).collect();
    let mut per_piece: HashMap<&PieceId, Vec<&QueuedNote>> = HashMap::new();
    for q in &queue.notes {
        per_piece.entry(&q.note.piece_id).or_default().push(q);
    }
    let fps = dataset.info().fps;
    for (piece, list) in &per_piece {
        let meta = meta.get(piece).ok_or_else(|| {
            DataError::invalid(
                dataset.metadata_path(),
                format!("piece {piece} is not in metadata.csv"),
            )
        })?;
        let motion = dataset.read_motion(&MotionSource::Captured, meta, &Joint::fingertips())?;
        for q in list {
            let frame = (fps.frame_at_or_after(q.note.onset_s) as usize).min(motion.n_frames() - 1);
            let svg = picture::render(&keyboard, &motion, frame, q);
            let path = dir.join(picture_name(q));
            write_atomic(&path, |w| std::io::Write::write_all(w, svg.as_bytes()))?;
        }
    }
    Ok(())
}

/// Pictures moved into place, and how to take them away again.
enum Published {
    /// The folder was made by this queue.
    Folder(PathBuf),
    /// These files were moved into a folder that was there already.
    Files(Vec<PathBuf>),
}

impl Published {
    fn undo(self) {
        match self {
            Published::Folder(dir) => {
                let _ = std::fs::remove_dir_all(dir);
            }
            Published::Files(files) => {
                for f in files {
                    let _ = std::fs::remove_file(f);
                }
            }
        }
    }
}

/// Moves the drawn pictures to `pictures`: the whole folder by one rename, or file by file
/// into a folder of that name that is there already.
fn publish_pictures(
    staging: &data_schema::durable::staging::StagingFolder,
    pictures: &Path,
) -> Result<Published, DataError> {
    staging.finish(|drawn| {
        if !pictures.exists() {
            std::fs::rename(drawn, pictures).map_err(|e| DataError::file(pictures, e))?;
            return Ok(Published::Folder(pictures.to_path_buf()));
        }
        let mut moved = Vec::new();
        let entries = std::fs::read_dir(drawn).map_err(|e| DataError::file(drawn, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| DataError::file(drawn, e))?;
            let to = pictures.join(entry.file_name());
            if let Err(e) = std::fs::rename(entry.path(), &to) {
                Published::Files(moved).undo();
                return Err(DataError::file(&to, e));
            }
            moved.push(to);
        }
        Ok(Published::Files(moved))
    })
}

/// Writes the review file `out`, its picture links into `pictures`.
fn write_review_file(queue: &Queue, pictures: &Path, out: &Path) -> Result<(), DataError> {
    let queued = &queue.notes;
    let picture_dir_name = pictures
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_atomic(out, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(COLUMNS)?;
        for (rank, q) in queued.iter().enumerate() {
            let f = &q.fingering;
            let (hand, finger) = f.code.assignment().expect("queued notes have a finger");
            let identity = Identity {
                piece_id: q.note.piece_id.to_string(),
                note_id: q.note.note_id,
                onset_s: q.note.onset_s,
                pitch: q.note.key.name(),
                proposed: f.code,
            };
            let row = [
                (rank + 1).to_string(),
                identity.piece_id.clone(),
                identity.note_id.to_string(),
                format!("{:.3}", q.note.onset_s),
                clock(q.note.onset_s),
                identity.pitch.clone(),
                q.note.key.index().to_string(),
                hand.letter().to_string(),
                finger.number().to_string(),
                f.runner_up.map(short).unwrap_or_default(),
                confidence(f.confidence),
                if f.review == ReviewState::Conflict {
                    "reviewers-disagree".to_string()
                } else {
                    f.reason.clone().unwrap_or_default()
                },
                q.neighbours[0].map(short).unwrap_or_default(),
                q.neighbours[1].map(short).unwrap_or_default(),
                format!("{picture_dir_name}/{}", picture_name(q)),
                String::new(),
                String::new(),
                String::new(),
                identity.checksum(),
            ];
            csv.write_record(row.map(to_cell))?;
        }
        csv.flush()
    })
}

pub(crate) fn picture_name(q: &QueuedNote) -> String {
    format!("{}_{}.svg", q.note.piece_id, q.note.note_id)
}

/// Writes the queue's table back with `review = queued` on its unreviewed rows.
pub(crate) fn mark_queued(dataset: &Dataset, queue: &Queue) -> Result<(), DataError> {
    let ids: HashSet<(&PieceId, u32)> = queue
        .notes
        .iter()
        .map(|q| (&q.note.piece_id, q.note.note_id))
        .collect();
    let mut rows = queue.rows.clone();
    for r in &mut rows {
        if r.review == ReviewState::Unreviewed && ids.contains(&(&r.piece_id, r.note_id)) {
            r.review = ReviewState::Queued;
        }
    }
    fingering::write(&dataset.fingering_path(), &rows)
}
