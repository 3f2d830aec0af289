//! Everything the cascade computes from the notes before any network runs, per piece and hand:
//! Stage 1's fingertips, the press mask, the fingering and context groups ([`crate::features`])
//! and the wrist's region offset. Training windows and inference both start here.

use crate::features::{self, CONTEXT_WIDTH, FINGERING_WIDTH};
use crate::stage1::{Press, fill_gaps, hand_tips, press_spans};
use crate::window::{LEN, LowPass};
use data_schema::PieceId;
use data_schema::dataset::Dataset;
use data_schema::keyboard::Keyboard;
use data_schema::tables::embeddings::Embeddings;
use data_schema::tables::fingering::Choice;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::{self, notes, pedal};
use data_schema::units::FrameRate;
use data_schema::{DataError, FingeringCode, Hand, Key};
use fingering::method::{Fingerer, Method};
use fingering::planner::PlanNote;
use fingering::repair::Repair;
use glam::Vec3;
use prior::{Prior, region_of};
use std::collections::HashMap;
use std::sync::Arc;

/// Where synthesis takes its fingering from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FingeringFrom {
    /// The dataset's tables, as `choice` reads them (annotated, extracted, or the truth).
    Dataset(Choice),
    /// A method on the notes alone (`fingering::method`), made playable, hands from the notes
    /// where they say and else assigned (`fingering::hands`): what a user with nothing but a
    /// MIDI file has.
    Notes(Method),
}

impl FingeringFrom {
    /// `best`, `truth`, … or a method's name (`auto`, `planner`, `argnn`).
    pub fn as_str(self) -> &'static str {
        match self {
            FingeringFrom::Dataset(choice) => choice.as_str(),
            FingeringFrom::Notes(method) => method.as_str(),
        }
    }
}

impl serde::Serialize for FingeringFrom {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// A fingering from the notes alone, judged.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct NotesFingering {
    /// How often it is the truth's, over the notes with a true finger; `None` where none has.
    pub vs_truth: Option<fingering::Agreement>,
    /// What making it playable found and changed ([`fingering::repair`]); `repair.left` is
    /// what the motion is driven by.
    pub repair: Repair,
}

impl NotesFingering {
    /// Both judgements added.
    fn add(&mut self, other: NotesFingering) {
        self.repair.add(other.repair);
        if let Some(theirs) = other.vs_truth {
            self.vs_truth.get_or_insert_default().add(theirs);
        }
    }
}

/// Each note's fingering code, by piece and note id.
pub(crate) type Codes = HashMap<(PieceId, u32), FingeringCode>;

/// Each note's finger as `fingerer` gives it (made playable), by piece and note id, and each
/// piece's fingering judged against `truth` and for playability.
pub(crate) fn fingered(
    all: &[notes::Note],
    truth: &tables::fingering::Fingerings,
    fingerer: &mut dyn Fingerer,
) -> Result<(Codes, HashMap<PieceId, NotesFingering>), DataError> {
    let mut by_piece: HashMap<&PieceId, Vec<&notes::Note>> = HashMap::new();
    for n in all {
        by_piece.entry(&n.piece_id).or_default().push(n);
    }
    // In piece order: a method may keep state between calls, and the same inputs must give
    // the same bytes.
    let mut pieces: Vec<_> = by_piece.into_iter().collect();
    pieces.sort_by(|a, b| a.0.cmp(b.0));
    let mut out = HashMap::new();
    let mut judged = HashMap::new();
    for (piece, notes) in pieces {
        let plain: Vec<PlanNote> = notes.iter().map(|&n| PlanNote::from(n)).collect();
        let named: Vec<Option<Hand>> = notes.iter().map(|n| n.hand).collect();
        let hands = fingering::hands::complete(&named, &plain);
        let mut judgement = NotesFingering::default();
        for hand in Hand::BOTH {
            let mine: Vec<usize> = (0..notes.len()).filter(|&i| hands[i] == hand).collect();
            let played: Vec<PlanNote> = mine.iter().map(|&i| plain[i]).collect();
            let (fingers, repair) = fingerer.finger_playably(hand, &played)?;
            judgement.repair.add(repair);
            for (&i, finger) in mine.iter().zip(fingers) {
                let code = FingeringCode::of(hand, finger);
                if let Some(true_code) = truth.get(piece, notes[i].note_id) {
                    judgement
                        .vs_truth
                        .get_or_insert_default()
                        .add(fingering::Agreement {
                            matched: usize::from(code == true_code),
                            notes: 1,
                        });
                }
                out.insert((piece.clone(), notes[i].note_id), code);
            }
        }
        judged.insert(piece.clone(), judgement);
    }
    Ok((out, judged))
}

/// The notes of every piece with the chosen fingering, the sustain pedal, and the external
/// embeddings where the user gives them.
pub struct Music {
    presses: HashMap<PieceId, Vec<Press>>,
    /// With [`FingeringFrom::Notes`]: each piece's fingering, judged.
    from_notes: Option<HashMap<PieceId, NotesFingering>>,
    pedal: HashMap<PieceId, Vec<(f64, u8)>>,
    embeddings: Option<PieceEmbeddings>,
}

/// The external embeddings of the pieces to run, each checked to cover its piece's frames.
struct PieceEmbeddings {
    width: usize,
    rows: HashMap<PieceId, Arc<[f32]>>,
}

impl Music {
    /// Reads the dataset's notes, the fingering of its tables as `choice` reads them, and
    /// `pedal.parquet` (none when absent).
    pub fn read(dataset: &Dataset, choice: Choice) -> Result<Music, DataError> {
        let all = notes::read(&dataset.notes_path())?;
        let codes = tables::fingering::chosen(dataset, choice)?;
        Music::with(dataset, &all, |n| codes.get(&n.piece_id, n.note_id), None)
    }

    /// Reads the dataset's notes and `pedal.parquet`, and fingers the notes of `pieces` with
    /// `fingerer` (made playable), judged against the dataset's true fingering where it has
    /// one. Only those pieces: the networks cost a fifth of a millisecond a note.
    pub fn fingered(
        dataset: &Dataset,
        pieces: &[PieceMeta],
        fingerer: &mut dyn Fingerer,
    ) -> Result<Music, DataError> {
        let wanted: std::collections::HashSet<&PieceId> =
            pieces.iter().map(|p| &p.piece_id).collect();
        let mut all = notes::read(&dataset.notes_path())?;
        all.retain(|n| wanted.contains(&n.piece_id));
        let truth = tables::fingering::chosen(dataset, Choice::Truth)?;
        let (codes, judged) = fingered(&all, &truth, fingerer)?;
        Music::with(
            dataset,
            &all,
            |n| codes.get(&(n.piece_id.clone(), n.note_id)).copied(),
            Some(judged),
        )
    }

    fn with(
        dataset: &Dataset,
        all: &[notes::Note],
        code_of: impl Fn(&notes::Note) -> Option<FingeringCode>,
        from_notes: Option<HashMap<PieceId, NotesFingering>>,
    ) -> Result<Music, DataError> {
        let mut presses: HashMap<PieceId, Vec<Press>> = HashMap::new();
        for n in all {
            if let Some(code) = code_of(n) {
                presses.entry(n.piece_id.clone()).or_default().push(Press {
                    key: n.key,
                    onset_s: n.onset_s,
                    offset_s: n.offset_s,
                    code,
                    velocity: n.velocity,
                });
            }
        }
        let mut pedal_by: HashMap<PieceId, Vec<(f64, u8)>> = HashMap::new();
        if dataset.pedal_path().exists() {
            for e in pedal::read(&dataset.pedal_path())? {
                pedal_by
                    .entry(e.piece_id)
                    .or_default()
                    .push((e.time_s, e.value));
            }
        }
        Ok(Music {
            presses,
            from_notes,
            pedal: pedal_by,
            embeddings: None,
        })
    }

    /// With [`FingeringFrom::Notes`]: the fingering of `pieces`, against the truth's (where
    /// the dataset has one) and for playability; `None` for the dataset's fingerings.
    pub fn notes_fingering(&self, pieces: &[PieceMeta]) -> Option<NotesFingering> {
        let judged = self.from_notes.as_ref()?;
        let mut out = NotesFingering::default();
        for p in pieces {
            if let Some(j) = judged.get(&p.piece_id) {
                out.add(*j);
            }
        }
        Some(out)
    }

    /// Adds `embeddings` to every frame's context, after the notes-built values. Each of
    /// `pieces` must have its every frame in the file, which is checked here, before any work.
    pub fn with_embeddings(
        mut self,
        embeddings: &Embeddings,
        pieces: &[PieceMeta],
    ) -> Result<Music, DataError> {
        let rows = pieces
            .iter()
            .map(|p| {
                let rows = embeddings.piece(&p.piece_id, p.n_frames as usize)?;
                Ok((p.piece_id.clone(), rows))
            })
            .collect::<Result<_, DataError>>()?;
        self.embeddings = Some(PieceEmbeddings {
            width: embeddings.width(),
            rows,
        });
        Ok(self)
    }

    /// Values per frame of the context the networks get: [`CONTEXT_WIDTH`] from the notes,
    /// plus the embeddings' width.
    pub fn context_width(&self) -> usize {
        CONTEXT_WIDTH + self.embeddings.as_ref().map_or(0, |e| e.width)
    }

    /// The piece's fingered notes (none for a piece without any).
    pub fn presses(&self, piece: &PieceId) -> &[Press] {
        self.presses
            .get(piece)
            .map(Vec::as_slice)
            .unwrap_or_default()
    }

    fn pedal(&self, piece: &PieceId) -> &[(f64, u8)] {
        self.pedal.get(piece).map(Vec::as_slice).unwrap_or_default()
    }
}

/// What the networks of one hand are given, frame by frame.
pub struct HandInputs {
    /// Stage 1's fingertips, thumb first.
    pub tips: Vec<[Vec3; 5]>,
    /// Which fingers press: their Y and Z stay Stage 1's.
    pub mask: Vec<[bool; 5]>,
    /// [`features::fingering`].
    pub fingering: Vec<[f32; FINGERING_WIDTH]>,
    /// [`features::context`], and the external embeddings.
    pub context: Context,
    /// The prior's wrist offset δ for the region the hand plays in, smoothed.
    pub wrist_offset: Vec<Vec3>,
}

/// One hand's per-frame context: the notes-built values ([`features::context`]), then the
/// piece's external embedding where there is one (the same for both hands).
pub struct Context {
    notes: Vec<[f32; CONTEXT_WIDTH]>,
    embedding: Option<(usize, Arc<[f32]>)>,
}

impl Context {
    /// Values per frame.
    pub fn width(&self) -> usize {
        CONTEXT_WIDTH + self.embedding.as_ref().map_or(0, |(w, _)| *w)
    }

    /// The window of [`LEN`] frames from `start`, row by row, [`Context::width`] values each;
    /// past the piece's end its last frame repeats (as [`crate::window::cut`] pads).
    pub fn window(&self, start: usize) -> Vec<f32> {
        let last = self.notes.len() - 1;
        let mut out = Vec::with_capacity(LEN * self.width());
        for t in start..start + LEN {
            let t = t.min(last);
            out.extend_from_slice(&self.notes[t]);
            if let Some((w, rows)) = &self.embedding {
                out.extend_from_slice(&rows[t * w..][..*w]);
            }
        }
        out
    }
}

/// How fast the wrist's region offset may change when the hand moves between regions, Hz.
const OFFSET_CUTOFF_HZ: f64 = 1.0;

/// The inputs of both hands of `piece`, left first.
pub fn piece_inputs(
    music: &Music,
    prior: &Prior,
    keyboard: &Keyboard,
    piece: &PieceMeta,
    fps: FrameRate,
) -> [HandInputs; 2] {
    let presses = music.presses(&piece.piece_id);
    let n = piece.n_frames as usize;
    Hand::BOTH.map(|hand| {
        let spans = press_spans(hand, presses, fps, n);
        let tips = hand_tips(prior, keyboard, hand, presses, fps, n);
        let mask = features::press_mask(&spans, n);
        let fingering = features::fingering(&spans, fps, n);
        let context = Context {
            notes: features::context(hand, presses, music.pedal(&piece.piece_id), fps, n),
            embedding: music.embeddings.as_ref().map(|e| {
                let rows = e
                    .rows
                    .get(&piece.piece_id)
                    .unwrap_or_else(|| panic!("with_embeddings checked piece {}", piece.piece_id));
                (e.width, rows.clone())
            }),
        };
        let wrist_offset = wrist_offset(prior, hand, &spans, fps, n);
        HandInputs {
            tips,
            mask,
            fingering,
            context,
            wrist_offset,
        }
    })
}

/// Per frame, the prior's wrist offset for the region of the mean pressed key, as the prior
/// measured it; between presses the key moves linearly from one press to the next (held
/// before the first and after the last; the hand's rest key when it plays nothing), and the
/// offset is low-passed so that crossing a region boundary is not a step.
fn wrist_offset(
    prior: &Prior,
    hand: Hand,
    spans: &[Vec<crate::stage1::PressSpan>; 5],
    fps: FrameRate,
    n: usize,
) -> Vec<Vec3> {
    let mut sum = vec![0.0f32; n];
    let mut count = vec![0u32; n];
    for list in spans {
        for s in list {
            for t in s.on..s.off {
                sum[t] += s.key.index() as f32;
                count[t] += 1;
            }
        }
    }
    let rest = match hand {
        Hand::Left => Key::new(27).expect("C3"),
        Hand::Right => Key::new(51).expect("C5"),
    };
    let known: Vec<Option<f32>> = (0..n)
        .map(|t| (count[t] > 0).then(|| sum[t] / count[t] as f32))
        .collect();
    let keys = fill_gaps(&known, rest.index() as f32, |a, b, k, n| {
        a + (b - a) * k as f32 / n as f32
    });
    let regions = &prior.hand(hand).wrist;
    let offsets: Vec<Vec3> = keys
        .iter()
        .map(|&k| prior::vec3(regions[region_of(k)].offset))
        .collect();
    let lp = LowPass::new(OFFSET_CUTOFF_HZ, fps.fps());
    let axes: [Vec<f32>; 3] =
        std::array::from_fn(|a| lp.filter(&offsets.iter().map(|v| v[a]).collect::<Vec<_>>()));
    (0..n)
        .map(|t| Vec3::new(axes[0][t], axes[1][t], axes[2][t]))
        .collect()
}
