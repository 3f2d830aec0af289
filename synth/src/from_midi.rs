//! `tipiano synth --midi`: a MIDI file alone to hands. The file is imported as `import midi`
//! imports it (tempo map, pedal, hands from track names or from two tracks that separate by
//! register), fingered (a method of `fingering::method` made playable, with hands assigned
//! where the file gives none, or a fingering file), and synthesised with the networks' own
//! prior; all of it lands as a one-piece dataset that every other command reads: notes (each
//! with the hand that plays it), fingering (`source = auto` for a method's), the piece in the
//! test split, the prior, the standard keyboard's meshes (the keys it was played on), and the
//! motion in `synthesized/` (`--motion synthesized`), apart from `motion/`, which only ever
//! holds what a capture recorded.
//!
//! All or nothing: the dataset is built in a staging folder and renamed into place at the end.

use crate::inputs::fingered;
use crate::model::Backend;
use crate::{Stage, SynthOptions, SynthReport};
use data_schema::dataset::{DataSource, DatasetInfo, files};
use data_schema::tables::csv_io;
use data_schema::tables::fingering::{self as fingering_table, NoteFingering, Source};
use data_schema::tables::metadata::{Difficulty, Period};
use data_schema::tables::notes::{self, Note};
use data_schema::tables::splits::{self, Split};
use data_schema::units::FrameRate;
use data_schema::{DataError, FingeringCode, Hand, Key};
use fingering::method::{Fingerer, Method};
use fingering::planner::PlanNote;
use fingering::playability::Playability;
use fingering::repair::Repair;
use import::midi::{HandCounts, HandsFrom};
use onnx::ModelStore;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// How far a fingering file's onset may lie from the MIDI note it fingers, seconds: a frame
/// and a half, more than the rounding of any file's times, less than any two strikes of one
/// key.
pub const ONSET_TOLERANCE_S: f64 = 0.025;

/// The period and difficulty written for a piece when the caller gives none: the dataset's
/// metadata needs both, and nothing in synthesis reads them (`dataset.json` says they stand in).
pub const STAND_IN: (Period, u8) = (Period::Classical, 5);

/// Where the notes' fingers come from.
#[derive(Clone, Debug, PartialEq)]
pub enum MidiFingering {
    /// A method on the notes alone, made playable, hands assigned where the file gives none.
    Notes(Method),
    /// A PIG file (`.pig`, `.txt`): each note's hand and finger, by onset and pitch.
    Pig(PathBuf),
    /// A CSV file with the columns `onset_s`, `pitch` (MIDI number) and `finger` (1–5 left,
    /// 6–10 right, thumb first), a row per note.
    Csv(PathBuf),
}

impl MidiFingering {
    /// A method's name (`auto`, `planner`, `argnn`), or a fingering file by its extension.
    pub fn parse(text: &str) -> Result<MidiFingering, String> {
        if let Some(method) = Method::parse(text) {
            return Ok(MidiFingering::Notes(method));
        }
        let path = PathBuf::from(text);
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("pig" | "txt") => Ok(MidiFingering::Pig(path)),
            Some("csv") => Ok(MidiFingering::Csv(path)),
            _ => Err(format!(
                "`{text}`: give auto, planner, argnn, a PIG file (.pig, .txt) or a CSV file \
                 (.csv: onset_s, pitch, finger)"
            )),
        }
    }

    /// The method's name, or the file.
    fn label(&self) -> String {
        match self {
            MidiFingering::Notes(method) => method.to_string(),
            MidiFingering::Pig(path) | MidiFingering::Csv(path) => path.display().to_string(),
        }
    }
}

/// What `synth --midi` is asked.
#[derive(Clone, Debug)]
pub struct MidiOptions {
    /// The performance.
    pub midi: PathBuf,
    /// Its fingering.
    pub fingering: MidiFingering,
    /// Musical period and Henle level for the metadata, if the caller knows them.
    pub period: Option<(Period, Difficulty)>,
    /// The stage whose motion is written.
    pub stage: Stage,
    /// The networks (and the prior shipped beside them).
    pub models: ModelStore,
    /// Which ONNX implementation runs them.
    pub backend: Backend,
    /// The dataset folder to create (new, or empty).
    pub out: PathBuf,
}

/// What `synth --midi` did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MidiReport {
    /// The dataset written.
    pub dataset: PathBuf,
    /// Its one piece.
    pub piece: String,
    /// What the import read of the file.
    pub import: import::ImportSummary,
    /// Where the file's hands came from: its tracks' names, two tracks that separate by
    /// register, or neither.
    pub hands_from: HandsFrom,
    /// How many notes got their hand which way (`none`: assigned by `fingering::hands`, or
    /// taken from the fingering file).
    pub hands: HandCounts,
    /// The method's name, or the fingering file.
    pub fingering: String,
    /// Whether a hand can play the fingering that drives the motion.
    pub playability: Playability,
    /// With a method: what making its fingering playable found and changed (a fingering file
    /// is the user's and is used as it is).
    pub repair: Option<Repair>,
    /// Whether the metadata's period and difficulty are [`STAND_IN`]s.
    pub metadata_stand_in: bool,
    /// The synthesis, scored on key contact (there is no motion to compare with).
    pub synth: SynthReport,
}

/// Imports `options.midi`, fingers it, synthesises `options.stage` and writes the one-piece
/// dataset `options.out`, all or nothing. `tick` is called once the piece is synthesised.
pub fn run(options: &MidiOptions, tick: impl Fn() + Sync) -> Result<MidiReport, DataError> {
    let files = [options.midi.clone()];
    // Every outside file is read before anything is written.
    let performances = import::read_midi(&files)?;
    let mut fingers = match &options.fingering {
        MidiFingering::Notes(method) => {
            Fingers::Notes(method.fingerer(&options.models, options.backend)?)
        }
        MidiFingering::Pig(path) => Fingers::Given(path, read_pig(path)?),
        MidiFingering::Csv(path) => Fingers::Given(path, read_csv(path)?),
    };
    let (period, difficulty) = options.period.unwrap_or((
        STAND_IN.0,
        Difficulty::new(STAND_IN.1).expect("a Henle level"),
    ));
    let meta = import::ImportMeta::Same { period, difficulty };
    // The prior the dataset gets is the networks': checked here, where an error names the
    // user's file, not the staging folder it would be copied into.
    crate::model::trained_prior(&options.models)?;
    let prior_files = [files::PRIOR, files::PRIOR_JSON]
        .into_iter()
        .map(|name| Ok((name, options.models.read(name, onnx::store::PRIOR_CAP)?)))
        .collect::<Result<Vec<_>, DataError>>()?;
    let info = info(options)?;
    data_schema::durable::staging::build_dataset(
        &options.out,
        "tipiano synth --midi",
        info,
        |dataset| {
            let imported = import::write_midi(dataset, &files, &performances, &meta)?;
            let all = notes::read(&dataset.notes_path())?;
            let pieces = dataset.pieces(None)?;
            let piece = pieces[0].piece_id.clone();
            if all.is_empty() {
                return Err(DataError::invalid(
                    &options.midi,
                    "has no note the keyboard can play: nothing to synthesise",
                ));
            }
            let (codes, playable, repair) = match &mut fingers {
                Fingers::Given(path, given) => {
                    let codes = matched(&all, given, path, &options.midi)?;
                    let playable = playability(&all, &codes);
                    (codes, playable, None)
                }
                Fingers::Notes(fingerer) => {
                    let (codes, judged) = fingered(&all, &Default::default(), fingerer.as_mut())?;
                    let codes = codes
                        .into_iter()
                        .map(|((_, note), code)| (note, code))
                        .collect();
                    let repair = judged[&piece].repair;
                    (codes, repair.left, Some(repair))
                }
            };
            let source = match options.fingering {
                MidiFingering::Notes(_) => Source::Auto,
                _ => Source::Truth,
            };
            let rows: Vec<NoteFingering> = all
                .iter()
                .map(|n| NoteFingering {
                    source,
                    ..NoteFingering::truth(piece.clone(), n.note_id, codes[&n.note_id])
                })
                .collect();
            fingering_table::write(&dataset.fingering_path(), &rows)?;
            // Each note with the hand that plays it: the file's where it names one (the fingering
            // agrees, `matched` checked), else the one it was assigned.
            let handed: Vec<Note> = all
                .iter()
                .map(|n| Note {
                    hand: codes[&n.note_id].hand(),
                    ..n.clone()
                })
                .collect();
            notes::write(&dataset.notes_path(), &handed)?;
            splits::write(&dataset.splits_path(), &[(piece.clone(), Split::Test)])?;
            // The keyboard the motion was made for (synthesis plays the standard one), so that
            // key contact and pictures are judged on the same keys.
            data_schema::mesh::PianoMesh::standard()
                .write_dir(&dataset.root().join(files::PIANO_DIR))?;
            for (name, bytes) in &prior_files {
                data_schema::durable::atomic::write_bytes_atomic(
                    &dataset.root().join(name),
                    bytes,
                )?;
            }
            let synth = crate::run::run_unclaimed(
                dataset,
                &pieces,
                &SynthOptions {
                    stage: options.stage,
                    models: options.models.clone(),
                    backend: options.backend,
                    ..SynthOptions::writing_to(dataset.root().join(files::SYNTHESIZED_DIR))
                },
                &tick,
            )?;
            Ok(MidiReport {
                dataset: options.out.clone(),
                piece: piece.to_string(),
                hands_from: performances[0].hands_from,
                hands: imported.hands.unwrap_or_default(),
                import: imported,
                fingering: options.fingering.label(),
                playability: playable,
                repair,
                metadata_stand_in: options.period.is_none(),
                // Where the files are once the staging folder is in place.
                synth: SynthReport {
                    out: options.out.join(files::SYNTHESIZED_DIR),
                    prior: options.out.join(files::PRIOR),
                    validity: synth.validity.map(|v| metrics::validity::ValidityReport {
                        motion: options
                            .out
                            .join(files::SYNTHESIZED_DIR)
                            .display()
                            .to_string(),
                        ..v
                    }),
                    ..synth
                },
            })
        },
    )
}

/// `dataset.json`: a MIDI import, with how its motion and fingering were made (the networks
/// by their hashes).
fn info(options: &MidiOptions) -> Result<DatasetInfo, DataError> {
    let mut info = DatasetInfo::new("midi synthesis", FrameRate::FURELISE, DataSource::Midi);
    let p = &mut info.provenance;
    p.insert(
        "importer".into(),
        format!("tipiano {} synth --midi", env!("CARGO_PKG_VERSION")).into(),
    );
    p.insert(
        "files".into(),
        vec![options.midi.display().to_string()].into(),
    );
    p.insert("fingering".into(), options.fingering.label().into());
    p.insert("stage".into(), options.stage.number().into());
    p.insert("models".into(), options.models.provenance()?);
    p.insert(
        "backend".into(),
        serde_json::to_value(options.backend).expect("a name"),
    );
    if options.period.is_none() {
        p.insert(
            "period_and_difficulty".into(),
            format!(
                "not given: {} / {} stand in (synthesis reads neither)",
                STAND_IN.0, STAND_IN.1
            )
            .into(),
        );
    }
    Ok(info)
}

/// The notes' fingers as read before anything is written: a method's networks loaded, or a
/// file's fingers.
enum Fingers<'a> {
    Notes(Box<dyn Fingerer>),
    Given(&'a Path, Vec<GivenFinger>),
}

/// A note's finger as a fingering file gives it, with where the file says it.
struct GivenFinger {
    /// `line 12`, `note 7`: for errors.
    place: String,
    onset_s: f64,
    key: Key,
    code: FingeringCode,
}

fn read_pig(path: &Path) -> Result<Vec<GivenFinger>, DataError> {
    Ok(import::pig::read(path)?
        .into_iter()
        .map(|n| GivenFinger {
            place: format!("note {}", n.id),
            onset_s: n.onset_s,
            key: n.key,
            code: FingeringCode::of(n.hand, n.finger),
        })
        .collect())
}

fn read_csv(path: &Path) -> Result<Vec<GivenFinger>, DataError> {
    // As a spreadsheet of another locale saves it, too: `;` between the fields.
    let table = csv_io::read_with(
        path,
        &["onset_s", "pitch", "finger"],
        csv_io::Leniency {
            semicolons: true,
            ..Default::default()
        },
    )?;
    table
        .records
        .iter()
        .map(|(line, record)| {
            let onset_s = table.decimal(*line, record, "onset_s", "a time in seconds")?;
            if !onset_s.is_finite() || onset_s < 0.0 {
                return Err(table.error(*line, "onset_s", format!("{onset_s} is not a time ≥ 0")));
            }
            let pitch: i64 = table.parse(*line, record, "pitch", "a MIDI pitch")?;
            let key =
                Key::from_midi(pitch).map_err(|e| table.error(*line, "pitch", e.to_string()))?;
            let finger: i64 = table.parse(*line, record, "finger", "a finger 1–10")?;
            let code = FingeringCode::new(finger)
                .filter(|c| c.assignment().is_some())
                .ok_or_else(|| {
                    table.error(
                        *line,
                        "finger",
                        format!("{finger} is not a finger: 1–5 left hand, 6–10 right, thumb first"),
                    )
                })?;
            Ok(GivenFinger {
                place: format!("line {line}"),
                onset_s,
                key,
                code,
            })
        })
        .collect()
}

/// Each note's finger from `given`: the entry on its key nearest its onset, within
/// [`ONSET_TOLERANCE_S`], each entry used once. A note without one, or an entry without a
/// note, is an error naming it: a fingering of another performance must not drive this one.
fn matched(
    all: &[Note],
    given: &[GivenFinger],
    file: &Path,
    midi: &Path,
) -> Result<HashMap<u32, FingeringCode>, DataError> {
    let mut by_key: HashMap<Key, Vec<usize>> = HashMap::new();
    for (i, g) in given.iter().enumerate() {
        by_key.entry(g.key).or_default().push(i);
    }
    let mut used = vec![false; given.len()];
    let mut codes = HashMap::new();
    let mut order: Vec<&Note> = all.iter().collect();
    order.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
    for n in order {
        let nearest = by_key
            .get(&n.key)
            .into_iter()
            .flatten()
            .filter(|&&i| !used[i] && (given[i].onset_s - n.onset_s).abs() <= ONSET_TOLERANCE_S)
            .min_by(|&&a, &&b| {
                let d = |i: usize| (given[i].onset_s - n.onset_s).abs();
                d(a).total_cmp(&d(b))
            })
            .copied();
        let Some(i) = nearest else {
            return Err(DataError::invalid(
                file,
                format!(
                    "has no finger for the {} at {:.3} s of {} (none on that key within {} ms \
                     of its onset): the file must finger every note of this performance",
                    n.key.name(),
                    n.onset_s,
                    midi.display(),
                    ONSET_TOLERANCE_S * 1000.0
                ),
            ));
        };
        used[i] = true;
        let g = &given[i];
        if let (Some(hand), Some(fingered)) = (n.hand, g.code.hand())
            && hand != fingered
        {
            return Err(DataError::invalid(
                file,
                format!(
                    "{}: finger {} (the {} hand's) for the {} at {:.3} s, which {} gives the {} \
                     hand (its track's name): one of the two is wrong",
                    g.place,
                    g.code.get(),
                    fingered,
                    n.key.name(),
                    n.onset_s,
                    midi.display(),
                    hand
                ),
            ));
        }
        codes.insert(n.note_id, g.code);
    }
    if let Some(i) = used.iter().position(|u| !u) {
        let g = &given[i];
        let twice = all
            .iter()
            .any(|n| n.key == g.key && (n.onset_s - g.onset_s).abs() <= ONSET_TOLERANCE_S);
        let what = if twice {
            format!(
                "fingers the {} at {:.3} s twice (once is kept, once is one too many)",
                g.key.name(),
                g.onset_s
            )
        } else {
            format!(
                "a finger for a {} at {:.3} s, a note {} does not have",
                g.key.name(),
                g.onset_s,
                midi.display()
            )
        };
        return Err(DataError::invalid(file, format!("{}: {what}", g.place)));
    }
    Ok(codes)
}

/// [`fingering::playability`] of a fingering file's `codes` on the notes, each hand apart.
fn playability(all: &[Note], codes: &HashMap<u32, FingeringCode>) -> Playability {
    let mut out = Playability::default();
    for hand in Hand::BOTH {
        let (played, fingers): (Vec<PlanNote>, Vec<_>) = all
            .iter()
            .filter_map(|n| match codes[&n.note_id].assignment() {
                Some((h, finger)) if h == hand => Some((PlanNote::from(n), finger)),
                _ => None,
            })
            .unzip();
        out.add(fingering::playability::check(hand, &played, &fingers));
    }
    out
}
