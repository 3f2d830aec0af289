//! `tipiano corpus generate`: the whole simulated corpus, piece by piece in parallel.
//!
//! Pieces are generated two (or as many as there are cores) at a time, each written as soon as
//! it is done ([`map_pieces`]), so memory holds a few pieces, never the corpus.
//! The dataset is built in a hidden folder beside the destination and renamed into place only
//! when every file is written, so an interrupted run leaves nothing half-written at `DIR`.

use crate::anthropometry::{Pianist, pianists};
use crate::gestures::gestures;
use crate::midi_out;
use crate::music::{PieceSpec, PlayedNote, compose, ms, perform};
use crate::noise::{NoiseModel, demand_factors};
use crate::performer::{HandPerformer, Press, Shifts};
use crate::rng::Rng;
use ::fingering::planner::{PlanNote, Rules, plan_with};
use data_schema::PieceId;
use data_schema::dataset::{DataSource, Dataset, DatasetInfo};
use data_schema::durable::staging::{build_dataset, piece_id_for};
use data_schema::keyboard::Keyboard;
use data_schema::mesh::PianoMesh;
use data_schema::parallel::map_pieces;
use data_schema::tables::boundaries::{self, Gesture};
use data_schema::tables::fingering::{self, NoteFingering, Source};
use data_schema::tables::metadata::{self, Difficulty, Period, PieceMeta};
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::notes::{self, Note};
use data_schema::units::FrameRate;
use data_schema::{DataError, Finger, FingeringCode, Hand, Joint};
use glam::Vec3;
use import::midi::{self, Skipped};
use std::path::{Path, PathBuf};

/// What to generate.
#[derive(Clone, Debug)]
pub struct CorpusOptions {
    /// Number of pieces.
    pub pieces: usize,
    /// Number of simulated pianists.
    pub pianists: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// Capture noise; `None` makes the captured motion equal the truth.
    pub noise: Option<NoiseModel>,
    /// Name of the noise setting, for the provenance (`furelise`, `none`, a path).
    pub noise_name: String,
    /// Real MIDI performances to play instead of composed pieces (one piece each; `pieces` is
    /// then ignored).
    pub midi: Vec<PathBuf>,
    /// The period recorded for MIDI pieces (a MIDI file does not say).
    pub midi_period: Period,
}

/// The FürElise-sized corpus the shipped networks were trained on: 153 pieces (about ten
/// hours) by 15 pianists, seed 0, the calibrated capture noise. `corpus generate` and `demo`
/// both start from it.
impl Default for CorpusOptions {
    fn default() -> CorpusOptions {
        CorpusOptions {
            pieces: 153,
            pianists: 15,
            seed: 0,
            noise: Some(NoiseModel::furelise()),
            noise_name: "furelise".into(),
            midi: Vec::new(),
            midi_period: Period::Classical,
        }
    }
}

/// What a run produced.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Pieces written.
    pub pieces: usize,
    /// Total duration, hours.
    pub hours: f64,
    /// Notes over all pieces.
    pub notes: usize,
    /// Motion frames per hand over all pieces.
    pub frames: usize,
    /// Gestures over both hands.
    pub gestures: usize,
    /// Notes of `--midi` files the keyboard could not take (none for composed pieces).
    pub skipped: Skipped,
    /// The true hands' shifts of place along the keyboard (more than 2 cm), over both hands.
    pub shifts: usize,
    /// The mean share of a shift done before the first note of the new place is touched.
    pub shift_share_before: Option<f64>,
    /// Frames of the true motion (per hand, summed) slowed to the performer's speed limit.
    pub slowed_frames: usize,
}

/// One piece's plan: what to write, before any of it is played.
#[derive(Clone, Debug)]
struct PieceTemplate {
    index: usize,
    id: PieceId,
    period: Period,
    difficulty: u8,
    duration_s: f64,
    pianist: usize,
    /// The notes, when they come from a MIDI file rather than the composer.
    given: Option<Vec<PlayedNote>>,
    /// What that MIDI file held that the keyboard could not take.
    skipped: Skipped,
}

/// A generated piece.
struct PieceOutput {
    meta: PieceMeta,
    notes: Vec<Note>,
    fingering: Vec<NoteFingering>,
    gestures: Vec<Gesture>,
    shifts: Shifts,
    slowed: usize,
}

/// Mean piece length that makes 153 pieces last ten hours, as FürElise does.
const MEAN_DURATION_S: f64 = 36_000.0 / 153.0;

/// Which pieces there will be: every period and every difficulty level 2..=9 spread evenly
/// (so that every split can hold every stratum), durations log-normal within 30 s – 10 min
/// around [`MEAN_DURATION_S`], pianists in turn.
fn templates(options: &CorpusOptions) -> Result<Vec<PieceTemplate>, DataError> {
    if !options.midi.is_empty() {
        return midi_templates(options);
    }
    let mut rng = Rng::stream(options.seed, 0x7E3);
    let n = options.pieces;
    let shuffled = |rng: &mut Rng, len: usize, modulo: usize| {
        let mut v: Vec<usize> = (0..len).map(|i| i % modulo).collect();
        for i in (1..v.len()).rev() {
            v.swap(i, rng.int(0, i as i64) as usize);
        }
        v
    };
    let periods = shuffled(&mut rng, n, Period::ALL.len());
    let levels = shuffled(&mut rng, n, 8);
    let raw: Vec<f64> = (0..n).map(|_| rng.gauss(0.0, 0.7).exp()).collect();
    // Scale to the mean, then clip; repeat so clipping does not shift the total much.
    let mut durations = raw.clone();
    for _ in 0..4 {
        let mean = durations.iter().sum::<f64>() / n.max(1) as f64;
        durations = durations
            .iter()
            .map(|d| (d * MEAN_DURATION_S / mean).clamp(30.0, 600.0))
            .collect();
    }
    Ok((0..n)
        .map(|i| PieceTemplate {
            index: i,
            id: PieceId::new(&format!("sim-{:03}", i + 1)).expect("a valid id"),
            period: Period::ALL[periods[i]],
            difficulty: 2 + levels[i] as u8,
            duration_s: ms(durations[i]),
            pianist: i % options.pianists.max(1),
            given: None,
            skipped: Skipped::default(),
        })
        .collect())
}

/// One piece per MIDI file: its notes rounded to whole milliseconds (so the MIDI file written
/// back holds them exactly), hands from the track names or else from `fingering::hands`, difficulty
/// estimated from the note rate (2 notes a second: level 2; each 1.2 more: one level up).
fn midi_templates(options: &CorpusOptions) -> Result<Vec<PieceTemplate>, DataError> {
    let mut taken = std::collections::HashSet::new();
    options
        .midi
        .iter()
        .enumerate()
        .map(|(index, path)| {
            let performance = midi::read(path)?;
            if performance.notes.is_empty() {
                return Err(DataError::invalid(path, "no notes on the 88 keys"));
            }
            // Notes whose track names no hand get the hand the search gives them.
            let plain: Vec<PlanNote> = performance.notes.iter().map(PlanNote::from).collect();
            let named: Vec<Option<Hand>> = performance.notes.iter().map(|n| n.hand).collect();
            let hands = ::fingering::hands::complete(&named, &plain);
            let mut notes: Vec<PlayedNote> = performance
                .notes
                .iter()
                .enumerate()
                .map(|(i, n)| PlayedNote {
                    onset_s: ms(n.onset_s),
                    offset_s: ms(n.offset_s).max(ms(n.onset_s) + 0.001),
                    key: n.key,
                    velocity: n.velocity,
                    hand: hands[i],
                })
                .collect();
            notes.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
            crate::music::untangle(&mut notes);
            let end = notes.iter().map(|n| n.offset_s).fold(0.0, f64::max);
            let rate = notes.len() as f64 / end.max(1.0);
            Ok(PieceTemplate {
                index,
                id: piece_id_for(path, &mut taken),
                period: options.midi_period,
                difficulty: (2.0 + ((rate - 2.0) / 1.2).round()).clamp(2.0, 9.0) as u8,
                duration_s: end,
                pianist: index % options.pianists.max(1),
                given: Some(notes),
                skipped: performance.skipped,
            })
        })
        .collect()
}

/// The most pieces a corpus may have.
pub const MAX_PIECES: usize = 2000;
/// The most pianists a corpus may have.
pub const MAX_PIANISTS: usize = 1000;

/// Generates the corpus into `out`, which must not exist yet or be an empty folder. `tick` is
/// called once per finished piece (for a progress bar).
pub fn generate(
    out: &Path,
    options: &CorpusOptions,
    tick: &(dyn Fn() + Sync),
) -> Result<Summary, DataError> {
    if options.pianists == 0 || options.midi.is_empty() && options.pieces == 0 {
        return Err(DataError::invalid(
            out,
            "need at least one piece and one pianist",
        ));
    }
    // Sizes from the command line are bounded before anything is allocated for them.
    if options.pieces > MAX_PIECES {
        return Err(DataError::invalid(
            out,
            format!(
                "{} pieces: at most {MAX_PIECES} (about 130 hours, 29 GB of motion and truth; the default 153 is FürElise's ten hours)",
                options.pieces
            ),
        ));
    }
    if options.pianists > MAX_PIANISTS {
        return Err(DataError::invalid(
            out,
            format!(
                "{} pianists: at most {MAX_PIANISTS} (each is a drawn hand held in memory; the default is 15)",
                options.pianists
            ),
        ));
    }
    let fps = FrameRate::FURELISE;
    let mut info = DatasetInfo::new("simulated", fps, DataSource::Simulated);
    info.provenance.insert(
        "generator".into(),
        format!("tipiano {}", env!("CARGO_PKG_VERSION")).into(),
    );
    info.provenance.insert("seed".into(), options.seed.into());
    info.provenance
        .insert("pieces".into(), options.pieces.into());
    info.provenance
        .insert("pianists".into(), options.pianists.into());
    info.provenance
        .insert("noise".into(), options.noise_name.clone().into());
    // The parameters themselves, so the dataset says how it was made even if the file changes.
    if let Some(model) = &options.noise {
        info.provenance.insert(
            "noise_parameters".into(),
            serde_json::to_value(model).expect("noise parameters serialise"),
        );
    }
    if !options.midi.is_empty() {
        let files: Vec<String> = options
            .midi
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        info.provenance.insert("midi".into(), files.into());
    }
    let templates = templates(options)?;
    build_dataset(out, "tipiano corpus generate", info, |dataset| {
        PianoMesh::standard().write_dir(&dataset.piano_dir())?;
        let keyboard = Keyboard::standard();
        let performers = pianists(options.seed, options.pianists);

        let outputs: Vec<PieceOutput> = map_pieces(&templates, |t| {
            let output = piece(dataset, t, &performers[t.pianist], &keyboard, options);
            tick();
            output
        })?;

        let shifts = outputs.iter().fold(Shifts::default(), |mut all, o| {
            all.add(o.shifts);
            all
        });
        let summary = Summary {
            pieces: outputs.len(),
            hours: outputs.iter().map(|o| o.meta.duration_s).sum::<f64>() / 3600.0,
            notes: outputs.iter().map(|o| o.notes.len()).sum(),
            frames: outputs.iter().map(|o| o.meta.n_frames as usize).sum(),
            gestures: outputs.iter().map(|o| o.gestures.len()).sum(),
            skipped: templates.iter().fold(Skipped::default(), |mut all, t| {
                all.add(t.skipped);
                all
            }),
            shifts: shifts.count,
            shift_share_before: shifts.share_before(),
            slowed_frames: outputs.iter().map(|o| o.slowed).sum(),
        };
        let metas: Vec<PieceMeta> = outputs.iter().map(|o| o.meta.clone()).collect();
        metadata::write(&dataset.metadata_path(), &metas)?;
        let all_notes: Vec<Note> = outputs
            .iter()
            .flat_map(|o| o.notes.iter().cloned())
            .collect();
        notes::write(&dataset.notes_path(), &all_notes)?;
        let all_fingering: Vec<NoteFingering> = outputs
            .iter()
            .flat_map(|o| o.fingering.iter().cloned())
            .collect();
        fingering::write(&dataset.truth_fingering_path(), &all_fingering)?;
        let all_gestures: Vec<Gesture> = outputs
            .iter()
            .flat_map(|o| o.gestures.iter().cloned())
            .collect();
        boundaries::write(&dataset.truth_boundaries_path(), &all_gestures)?;
        Ok(summary)
    })
}

/// Composes, fingers, performs and captures one piece, writing its motion and MIDI files.
fn piece(
    dataset: &Dataset,
    t: &PieceTemplate,
    pianist: &Pianist,
    keyboard: &Keyboard,
    options: &CorpusOptions,
) -> Result<PieceOutput, DataError> {
    let mut rng = Rng::stream(options.seed, 1 + t.index as u64);
    let spec = PieceSpec::draw(&mut rng, t.period, t.difficulty, t.duration_s);
    let mut played = match &t.given {
        Some(notes) => notes.clone(),
        None => {
            let score = compose(&mut rng, &spec);
            perform(&mut rng, &spec, &score)
        }
    };
    let fingers = finger_and_fit(&mut played, keyboard);
    let duration_s = ms(played.iter().map(|n| n.offset_s).fold(0.0, f64::max) + 1.0);
    let fps = dataset.info().fps;
    let n_frames = fps.frames_in(duration_s) as usize;

    let mut truth: [Vec<[Vec3; Joint::COUNT]>; 2] = Default::default();
    let (mut shifts, mut slowed) = (Shifts::default(), 0);
    let mut hand_gestures: [Vec<(f64, f64)>; 2] = Default::default();
    for hand in Hand::BOTH {
        let mine: Vec<usize> = (0..played.len())
            .filter(|&i| played[i].hand == hand)
            .collect();
        hand_gestures[hand.index()] = gestures(
            &mine
                .iter()
                .map(|&i| (played[i].onset_s, played[i].offset_s))
                .collect::<Vec<_>>(),
            duration_s,
        );
        let presses: Vec<Press> = mine
            .iter()
            .map(|&i| Press {
                finger: fingers[i],
                key: played[i].key,
                onset_s: played[i].onset_s,
                offset_s: played[i].offset_s,
                velocity: played[i].velocity,
            })
            .collect();
        let performer = HandPerformer {
            hand,
            model: &pianist.hand,
            touch: &pianist.touch,
            keyboard,
            fps,
            n_frames,
            gestures: &hand_gestures[hand.index()],
        };
        let performance = performer.perform(&presses, &mut rng);
        truth[hand.index()] = performance.joints;
        shifts.add(performance.shifts);
        slowed += performance.slowed;
    }
    let captured = match &options.noise {
        None => truth.clone(),
        Some(model) => {
            let onsets: Vec<f64> = played.iter().map(|n| n.onset_s).collect();
            let demand = demand_factors(model, t.difficulty, &onsets, n_frames, fps);
            Hand::BOTH.map(|h| model.apply(&truth[h.index()], &demand, fps, &mut rng))
        }
    };
    let to_motion = |hands: &[Vec<[Vec3; Joint::COUNT]>; 2]| {
        let flat = |h: usize| hands[h].iter().flatten().copied().collect::<Vec<_>>();
        Motion::new(Joint::all().collect(), flat(0), flat(1))
            .expect("21 joints for every frame of both hands")
    };
    motion::write(&dataset.truth_path(&t.id), &to_motion(&truth))?;
    motion::write(&dataset.motion_path(&t.id), &to_motion(&captured))?;
    midi_out::write(&dataset.midi_path(&t.id), &played)?;

    let key_name = crate::music::harmony::key_name(spec.tonality);
    let meta = PieceMeta {
        piece_id: t.id.clone(),
        title: match &t.given {
            Some(_) => format!("{} (simulated performance of the MIDI file)", t.id),
            None => format!("{} study no. {} in {key_name}", t.period, t.index + 1),
        },
        composer: match &t.given {
            Some(_) => "unknown (MIDI file)".to_string(),
            None => format!("Tipiano simulator ({})", t.period),
        },
        period: t.period,
        difficulty: Difficulty::new(t.difficulty).expect("levels 2..=9"),
        pianist_id: pianist.id.clone(),
        duration_s,
        n_frames: n_frames as u32,
    };
    let notes = played
        .iter()
        .enumerate()
        .map(|(i, n)| Note {
            piece_id: t.id.clone(),
            note_id: i as u32,
            onset_s: n.onset_s,
            offset_s: n.offset_s,
            key: n.key,
            velocity: n.velocity,
            hand: Some(n.hand),
        })
        .collect();
    let fingering = played
        .iter()
        .enumerate()
        .map(|(i, n)| {
            NoteFingering::truth(
                t.id.clone(),
                i as u32,
                FingeringCode::of(n.hand, fingers[i]),
            )
        })
        .collect();
    let gestures = Hand::BOTH
        .iter()
        .flat_map(|&hand| {
            hand_gestures[hand.index()]
                .iter()
                .enumerate()
                .map(move |(g, &(placed_s, lifted_s))| Gesture {
                    piece_id: t.id.clone(),
                    hand,
                    gesture: g as u32,
                    placed_s,
                    lifted_s,
                    source: Source::Truth,
                })
        })
        .collect();
    Ok(PieceOutput {
        meta,
        notes,
        fingering,
        gestures,
        shifts,
        slowed,
    })
}

/// Mean speed of a fingertip moving to its next key, m/s (peaks are 1.5 times this).
const TRAVEL_SPEED: f64 = 1.5;

/// The widest a hand holds keys apart, metres between key centres: about a tenth.
const HAND_SPAN: f32 = 0.19;

/// Plans each hand's fingering, then releases a note early where its finger needs the time to
/// reach its next key: a pianist cannot hold a key with a finger that has moved on, and lets go
/// early before a leap. The finger travels at [`TRAVEL_SPEED`] on average. A note still held
/// when the hand must play beyond [`HAND_SPAN`] from it is let go in time for the hand to get
/// there at that speed (it is moving to another register).
pub fn finger_and_fit(played: &mut [PlayedNote], keyboard: &Keyboard) -> Vec<Finger> {
    let mut fingers = vec![Finger::Thumb; played.len()];
    for hand in Hand::BOTH {
        let mine: Vec<usize> = (0..played.len())
            .filter(|&i| played[i].hand == hand)
            .collect();
        let plan_notes: Vec<PlanNote> = mine
            .iter()
            .map(|&i| PlanNote {
                key: played[i].key,
                onset_s: played[i].onset_s,
                offset_s: played[i].offset_s,
            })
            .collect();
        // The simulated pianist's own rules (it lets go of a key as its finger moves on,
        // below): the corpus stays as its networks were trained on.
        let planned = plan_with(hand, &plan_notes, Rules::Simulated);
        for (&i, f) in mine.iter().zip(planned) {
            fingers[i] = f;
        }
        let mut last: [Option<usize>; 5] = [None; 5];
        for &i in &mine {
            let f = fingers[i].number() as usize - 1;
            if let Some(j) = last[f] {
                let distance = (keyboard.key(played[i].key).centre_y()
                    - keyboard.key(played[j].key).centre_y())
                .abs();
                let latest = ms(played[i].onset_s - 0.03 - f64::from(distance) / TRAVEL_SPEED);
                if played[j].offset_s > latest {
                    played[j].offset_s = latest.max(ms(played[j].onset_s + 0.02));
                }
            }
            last[f] = Some(i);
        }
        let mut by_onset = mine.clone();
        by_onset.sort_by(|&a, &b| played[a].onset_s.total_cmp(&played[b].onset_s));
        let mut held: Vec<usize> = Vec::new();
        for &i in &by_onset {
            let (y, onset) = (keyboard.key(played[i].key).centre_y(), played[i].onset_s);
            held.retain(|&j| played[j].offset_s > onset - 0.2);
            for &j in &held {
                let beyond = (keyboard.key(played[j].key).centre_y() - y).abs() - HAND_SPAN;
                if beyond > 0.0 {
                    // Time for the hand to move by what the span cannot take.
                    let latest = ms(onset - 0.05 - f64::from(beyond) / TRAVEL_SPEED);
                    if played[j].offset_s > latest {
                        played[j].offset_s = latest.max(ms(played[j].onset_s + 0.02));
                    }
                }
            }
            held.push(i);
        }
    }
    fingers
}
