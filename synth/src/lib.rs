//! Hand-motion synthesis from MIDI notes and fingering: the paper's cascade ([`Stage`]).
//! Stage 1 puts the fingertips where the position prior says ([`stage1`]); Stages 2 and 3
//! refine them and add the wrist through three networks run from ONNX files ([`cascade`],
//! [`model`]), with the geometric guarantees applied in Rust after each ([`guarantees`]);
//! Stage 4 places the 15 joints between Stage 3's wrist and fingertips, which it keeps
//! exactly, through two more ([`pose`]), and then keeps the hand a hand ([`hand_kept`]: bones
//! within their lengths, the wrist and knuckles moved where a tip is beyond its finger's
//! reach, the hands apart), counting every repair with its time.
//! The output is a motion file per piece with the joints the stage has (the others absent),
//! which `metrics f1` and `metrics pose` read like any motion.
//!
//! `tipiano synth` is one call, [`run`]: the asked stage's motion for a split's pieces, scored
//! beside the captured motion with every earlier stage ([`score`]). The networks' training
//! material comes from [`training`], which shares the inputs and windows with inference.
#![deny(missing_docs)]

pub mod cascade;
pub mod features;
pub mod from_midi;
pub mod guarantees;
pub mod hand_kept;
pub mod inputs;
pub mod model;
pub mod pose;
pub mod score;
pub mod stage1;
pub mod training;
pub mod window;

use cascade::{HandMotion, Models};
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::keyboard::Keyboard;
use data_schema::parallel::map_pieces;
use data_schema::tables::fingering::Choice;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::{self, Motion};
use data_schema::{DataError, Finger, Joint};
use glam::Vec3;
use guarantees::Masking;
use inputs::{FingeringFrom, Music, piece_inputs};
use model::{Backend, Network};
use onnx::ModelStore;
use pose::PoseModels;
use prior::Prior;
use score::{MethodRow, PressSplit, score};
use std::path::{Path, PathBuf};

/// A stage of the synthesis cascade.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Stage {
    /// Statistical fingertips from notes, fingering and the position prior ([`stage1`]).
    One,
    /// Fingertips refined by R1 and R2 and smoothed ([`cascade`]).
    Two,
    /// Stage 2's fingertips and the wrist ([`cascade`]).
    Three,
    /// Stage 3's wrist and fingertips with the 15 joints between them: whole hands ([`pose`]).
    Four,
}

impl Stage {
    /// Every stage this version runs, in cascade order.
    pub const ALL: [Stage; 4] = [Stage::One, Stage::Two, Stage::Three, Stage::Four];

    /// The stage numbered `n` as the paper numbers them, if this version has it.
    pub fn from_number(n: u8) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.number() == n)
    }

    /// The paper's number of the stage.
    pub fn number(self) -> u8 {
        match self {
            Stage::One => 1,
            Stage::Two => 2,
            Stage::Three => 3,
            Stage::Four => 4,
        }
    }

    /// Its row label in tables: `Stage 1`.
    pub fn label(self) -> String {
        format!("Stage {}", self.number())
    }
}

/// Pieces synthesised at once: their inputs are held in memory together.
const CHUNK: usize = 8;

/// What to synthesise.
#[derive(Clone, Debug)]
pub struct SynthOptions {
    /// The stage whose output is written.
    pub stage: Stage,
    /// Which fingering drives the fingers.
    pub fingering: FingeringFrom,
    /// Folder for the `<piece>.parquet` motion files: new, empty, or one `synth` wrote
    /// before ([`data_schema::output::Output::SynthFolder`]).
    pub out: PathBuf,
    /// Replace the motion of a folder `synth` wrote before.
    pub force: bool,
    /// The networks (Stages 2 to 4).
    pub models: ModelStore,
    /// Which ONNX implementation runs them.
    pub backend: Backend,
    /// Hard Y/Z masking during presses (off only for the ablation).
    pub masking: Masking,
    /// Score pieces the networks were trained on all the same.
    pub allow_leakage: bool,
    /// External per-frame embeddings added to the networks' context (networks trained on the
    /// same kind are needed).
    pub embeddings: Option<PathBuf>,
}

/// What `synth` did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SynthReport {
    /// Where the motion went.
    pub out: PathBuf,
    /// Pieces synthesised.
    pub pieces: usize,
    /// The networks used (Stages 2 to 4): their folder, or [`onnx::store::BUILT_IN`].
    pub models: Option<String>,
    /// Their backend.
    pub backend: Option<Backend>,
    /// The prior Stage 1 used: the dataset's, else the one shipped with the networks.
    pub prior: PathBuf,
    /// The masking.
    pub masking: Masking,
    /// The external embeddings in the context, if any.
    pub embeddings: Option<PathBuf>,
    /// Pieces scored that the networks were trained or validated on (only with
    /// `--allow-leakage`): their rows flatter the networks.
    pub leaked: Vec<String>,
    /// What the rows' `vs_reference` figures are measured against: the ground truth, else the
    /// captured motion; `None` where the dataset has neither for every piece (a MIDI file
    /// alone), and the rows are key contact only.
    pub reference: Option<String>,
    /// The captured motion and each stage up to the asked one, scored on those pieces.
    pub rows: Vec<MethodRow>,
    /// The fingertip error of Stage 1 and of the last fingertip stage, pressing and free
    /// frames apart, against the same reference as `rows`.
    pub press_split: Vec<(String, PressSplit)>,
    /// Stage 4: whose bones the hands were given, and what its smoothing changed.
    pub pose: Option<PoseSummary>,
    /// The fingering that drove the fingers.
    pub fingering: FingeringFrom,
    /// With a method on the notes (`auto`, `planner`, `argnn`): how often its finger is the
    /// truth's (where the dataset has one), and what making it playable changed.
    pub notes_fingering: Option<inputs::NotesFingering>,
    /// At Stage 4, `metrics validity` of the motion written (the pieces' bones against the
    /// hand the networks were given), so the table says when the hands are not a hand's.
    pub validity: Option<metrics::validity::ValidityReport>,
}

/// What Stage 4 did beside its motion.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PoseSummary {
    /// Pieces whose hands got the pianist's bones, measured from the captured motion.
    pub bones_from_capture: usize,
    /// Pieces without a captured 21-joint motion, given the networks' default hand.
    pub bones_default: usize,
    /// Mean distance Stage 4.3's smoothing moved a joint from Stage 4.2, mm (the paper's
    /// final smoothing: under 2 mm).
    pub smoothing_change_mm: f64,
    /// What Stage 4.4 repaired to keep the hands hands, per piece where it changed anything.
    pub repairs: Vec<PieceRepairs>,
}

/// Stage 4.4's repairs of one piece ([`hand_kept::Repairs`]).
#[derive(Clone, Debug, serde::Serialize)]
pub struct PieceRepairs {
    /// The piece.
    pub piece_id: String,
    /// What was repaired, with the moments.
    #[serde(flatten)]
    pub repairs: hand_kept::Repairs,
}

/// Synthesises `options.stage` for `pieces` from the dataset's notes, fingering and prior,
/// writes it to `options.out` and scores it and every earlier stage beside the captured
/// motion. Everything is written to a staging folder first: on any error `out` is untouched.
///
/// With [`FingeringFrom::Notes`] the cascade runs twice, on the annotated fingering (`best`)
/// and on the method's, and the report holds both sets of rows, the method's labelled with its
/// name (`(auto)`: the paper's table sets Tipiano_auto beside Tipiano); `out` gets the
/// method's motion. `tick` is called once a piece each time.
///
/// `out` is claimed before any work ([`data_schema::output::claim`]): never a dataset's own
/// folder, a folder of someone else's files, or one another command is writing; and it is
/// marked as `synth`'s ([`data_schema::output::SYNTH_MARKER`]).
pub fn run(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &SynthOptions,
    tick: impl Fn() + Sync,
) -> Result<SynthReport, DataError> {
    let _claim = data_schema::output::claim(
        &options.out,
        data_schema::output::Output::SynthFolder,
        options.force,
        "tipiano synth",
    )?;
    let report = run_unclaimed(dataset, pieces, options, &tick)?;
    data_schema::atomic::write_bytes_atomic(
        &options.out.join(data_schema::output::SYNTH_MARKER),
        b"motion written by tipiano synth\n",
    )?;
    Ok(report)
}

/// [`run`] into a folder the caller owns (the `synthesized/` of the dataset `synth --midi` is
/// building), unclaimed and unmarked.
pub(crate) fn run_unclaimed(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &SynthOptions,
    tick: &(impl Fn() + Sync),
) -> Result<SynthReport, DataError> {
    let FingeringFrom::Notes(method) = options.fingering else {
        return run_once(dataset, pieces, options, tick);
    };
    let beside = data_schema::staging::folder_beside(&options.out, ".tipiano-annotated-")?;
    let annotated_options = SynthOptions {
        fingering: FingeringFrom::Dataset(Choice::Best),
        out: beside.path().join("motion"),
        ..options.clone()
    };
    let annotated = run_once(dataset, pieces, &annotated_options, tick)?;
    let mut auto = run_once(dataset, pieces, options, tick)?;
    let auto_label = |label: &str| format!("{label} ({method})");
    let first_stage = auto
        .rows
        .iter()
        .position(|r| r.method == Stage::One.label())
        .expect("Stage 1 is always a row");
    let auto_rows = auto.rows.split_off(first_stage).into_iter().map(|mut r| {
        r.method = auto_label(&r.method);
        if let Some(paired) = r.vs_baseline.as_mut() {
            paired.against = auto_label(&paired.against);
        }
        r
    });
    auto.rows = annotated.rows.into_iter().chain(auto_rows).collect();
    let auto_splits = std::mem::take(&mut auto.press_split)
        .into_iter()
        .map(|(label, split)| (auto_label(&label), split));
    auto.press_split = annotated
        .press_split
        .into_iter()
        .chain(auto_splits)
        .collect();
    Ok(auto)
}

/// [`run`] with one fingering.
fn run_once(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &SynthOptions,
    tick: &(impl Fn() + Sync),
) -> Result<SynthReport, DataError> {
    if pieces.is_empty() {
        return Err(DataError::invalid(
            dataset.splits_path(),
            "no pieces to synthesise: the split is empty",
        ));
    }
    // A dataset without a prior of its own (MIDI alone) uses the one the networks were
    // trained with, shipped beside them. (A build stopped after its commit is the dataset's.)
    let own = data_schema::together::current(dataset.root(), data_schema::dataset::files::PRIOR)?;
    let (prior_path, prior) = match options.stage {
        Stage::Two | Stage::Three | Stage::Four if !own.exists() => (
            options.models.path(data_schema::dataset::files::PRIOR),
            model::trained_prior(&options.models)?,
        ),
        _ => (dataset.prior_path(), Prior::read(&dataset.prior_path())?),
    };
    let mut music = match options.fingering {
        FingeringFrom::Dataset(choice) => Music::read(dataset, choice)?,
        FingeringFrom::Notes(method) => Music::fingered(
            dataset,
            pieces,
            method.fingerer(&options.models, options.backend)?.as_mut(),
        )?,
    };
    if let Some(path) = &options.embeddings {
        if options.stage == Stage::One {
            return Err(DataError::invalid(
                path,
                "Stage 1 has no networks to give embeddings to: ask for --stage 2, 3 or 4",
            ));
        }
        music = music.with_embeddings(&data_schema::tables::embeddings::read(path)?, pieces)?;
    }
    let mut models = match options.stage {
        Stage::One => None,
        Stage::Two | Stage::Three | Stage::Four => Some(Models::load(
            &options.models,
            options.backend,
            music.context_width(),
        )?),
    };
    let mut pose_models = match options.stage {
        Stage::Four => Some(PoseModels::load(
            &options.models,
            options.backend,
            music.context_width(),
        )?),
        _ => None,
    };
    let mut networks: Vec<&Network> = models.iter().flat_map(|m| m.networks()).collect();
    networks.extend(pose_models.iter().flat_map(|m| m.networks()));
    let leaked = leakage(
        &options.models.path(""),
        &networks,
        pieces,
        options.allow_leakage,
    )?;
    let staging = Staging::beside(&options.out)?;
    let fps = dataset.info().fps;
    let keyboard = Keyboard::standard();
    // The dataset's own piano, as `metrics validity` judges the motion against it.
    let keys = metrics::contact::ContactGeometry::new(&dataset.piano()?);
    let captured = every_piece_has(dataset, pieces, &MotionSource::Captured);
    let reference = match dataset.reference_motion() {
        MotionSource::Captured if !captured => None,
        r => Some(r),
    };
    let (mut split_first, mut split_last) = (PressSplit::default(), PressSplit::default());
    let mut pose_summary = PoseSummary::default();
    let mut pose_change = pose::SmoothingChange::default();
    for chunk in pieces.chunks(CHUNK) {
        let inputs = map_pieces(chunk, |piece| {
            Ok::<_, DataError>(piece_inputs(&music, &prior, &keyboard, piece, fps))
        })?;
        let references = match &reference {
            Some(reference) => map_pieces(chunk, |piece| {
                let m = dataset.read_motion(reference, piece, &stage1::tip_joints())?;
                Ok::<_, DataError>(Some(reference_tips(&m)))
            })?,
            None => vec![None; chunk.len()],
        };
        for ((piece, input), reference) in chunk.iter().zip(&inputs).zip(&references) {
            let tips = |h: usize| input[h].tips.clone();
            staging.write(Stage::One.label(), piece, tip_motion([tips(0), tips(1)]))?;
            for (hand, reference) in input.iter().zip(reference.iter().flatten()) {
                for ((tips, mask), truth) in hand.tips.iter().zip(&hand.mask).zip(reference) {
                    split_first.add(tips, truth, mask);
                }
            }
        }
        let mut finished: Vec<[HandMotion; 2]> = Vec::new();
        if let Some(models) = models.as_mut() {
            cascade::run(
                models,
                &inputs,
                fps,
                options.masking,
                &keyboard,
                |i, hands| {
                    if let Some(reference) = &references[i] {
                        for (h, hand) in hands.iter().enumerate() {
                            for (t, tips) in hand.smoothed.iter().enumerate() {
                                split_last.add(tips, &reference[h][t], &inputs[i][h].mask[t]);
                            }
                        }
                    }
                    staging.write_cascade(&chunk[i], &hands)?;
                    if pose_models.is_some() {
                        finished.push(hands);
                    } else {
                        tick();
                    }
                    Ok(())
                },
            )?;
        } else {
            chunk.iter().for_each(|_| tick());
        }
        if let Some(pose_models) = pose_models.as_mut() {
            let bones = map_pieces(chunk, |piece| pianist_bones(dataset, piece))?;
            let given: Vec<pose::PoseInput> = inputs
                .iter()
                .zip(&finished)
                .zip(&bones)
                .map(|((inputs, motion), bones)| pose::PoseInput {
                    inputs,
                    motion,
                    bones: bones.unwrap_or([pose_models.default_bones; 2]),
                })
                .collect();
            let hands = pose::run(pose_models, &given, fps)?;
            for (((piece, (motion, hands)), bones), given) in chunk
                .iter()
                .zip(finished.iter().zip(&hands))
                .zip(&bones)
                .zip(&given)
            {
                let repairs = staging.write_pose(piece, motion, hands, given, &keys, fps)?;
                if repairs.any() {
                    pose_summary.repairs.push(PieceRepairs {
                        piece_id: piece.piece_id.to_string(),
                        repairs,
                    });
                }
                pose_change.add(hands);
                match bones {
                    Some(_) => pose_summary.bones_from_capture += 1,
                    None => pose_summary.bones_default += 1,
                }
                tick();
            }
        }
    }
    let pose_summary = pose_models.as_ref().map(|_| PoseSummary {
        smoothing_change_mm: pose_change.mean_mm(),
        ..pose_summary
    });
    let labels = sub_stages(options.stage);
    let mut motions = Vec::new();
    if captured {
        motions.push(("captured motion".to_string(), MotionSource::Captured));
    }
    // Every row is tested against Stage 1's.
    let baseline = motions.len();
    motions.extend(
        labels
            .iter()
            .map(|l| (l.clone(), MotionSource::Dir(staging.dir(l)))),
    );
    let rows = score(
        dataset,
        pieces,
        &motions,
        baseline,
        reference.as_ref(),
        captured,
    )?;
    let last = labels.last().expect("Stage 1 at least");
    let validity = match &pose_models {
        Some(pose_models) => Some(metrics::validity::report(
            dataset,
            pieces,
            &MotionSource::Dir(staging.dir(last)),
            Some(pose_models.default_bones),
            &metrics::validity::THRESHOLDS,
        )?),
        None => None,
    };
    staging.publish(last, &options.out)?;
    let mut press_split = Vec::new();
    if reference.is_some() {
        press_split.push((Stage::One.label(), split_first));
        if options.stage != Stage::One {
            press_split.push(("Stage 2.3".to_string(), split_last));
        }
    }
    Ok(SynthReport {
        out: options.out.clone(),
        pieces: pieces.len(),
        models: models.as_ref().map(|m| m.store.label()),
        backend: models.as_ref().map(|_| options.backend),
        prior: prior_path,
        masking: options.masking,
        embeddings: options.embeddings.clone(),
        leaked,
        reference: reference.map(|r| r.label()),
        rows,
        press_split,
        pose: pose_summary,
        fingering: options.fingering,
        notes_fingering: music.notes_fingering(pieces),
        validity,
    })
}

/// Whether every piece of `pieces` has a motion file from `source`.
fn every_piece_has(dataset: &Dataset, pieces: &[PieceMeta], source: &MotionSource) -> bool {
    pieces
        .iter()
        .all(|p| source.path(dataset, &p.piece_id).exists())
}

/// Both hands' bones as the piece's captured motion measures them, left first; `None` where
/// the dataset has no captured 21-joint motion of the piece (a MIDI file alone).
fn pianist_bones(
    dataset: &Dataset,
    piece: &PieceMeta,
) -> Result<Option<[[f32; metrics::skeleton::BONES]; 2]>, DataError> {
    if !MotionSource::Captured
        .path(dataset, &piece.piece_id)
        .exists()
    {
        return Ok(None);
    }
    let all: Vec<Joint> = Joint::all().collect();
    let captured = dataset.read_motion(&MotionSource::Captured, piece, &all)?;
    Ok(pose::pianist_bones(&captured))
}

/// The fingertips of both hands of a reference motion, per frame, thumb first.
fn reference_tips(m: &Motion) -> [Vec<[Vec3; 5]>; 2] {
    let tips = stage1::tip_joints();
    data_schema::Hand::BOTH.map(|hand| {
        (0..m.n_frames())
            .map(|t| tips.map(|j| m.position(hand, t, j).unwrap_or(Vec3::NAN)))
            .collect()
    })
}

/// The row labels up to `stage`, in cascade order.
fn sub_stages(stage: Stage) -> Vec<String> {
    let all = [
        "Stage 1",
        "Stage 2.1",
        "Stage 2.2",
        "Stage 2.3",
        "Stage 3",
        "Stage 4.1",
        "Stage 4.2",
        "Stage 4.3",
        "Stage 4.4",
    ];
    let upto = match stage {
        Stage::One => 1,
        Stage::Two => 4,
        Stage::Three => 5,
        Stage::Four => 9,
    };
    all[..upto].iter().map(|s| s.to_string()).collect()
}

/// The scored pieces the networks (from `dir`) saw in training; an error unless `allow` says
/// to go on.
fn leakage(
    dir: &Path,
    networks: &[&Network],
    pieces: &[PieceMeta],
    allow: bool,
) -> Result<Vec<String>, DataError> {
    let seen: std::collections::BTreeSet<&String> = networks
        .iter()
        .flat_map(|n| {
            let t = &n.card.training;
            t.train_pieces.iter().chain(&t.val_pieces)
        })
        .collect();
    let leaked: Vec<String> = pieces
        .iter()
        .map(|p| p.piece_id.as_str().to_string())
        .filter(|id| seen.contains(id))
        .collect();
    if !leaked.is_empty() && !allow {
        let shown: Vec<&str> = leaked.iter().take(10).map(String::as_str).collect();
        return Err(DataError::invalid(
            dir,
            format!(
                "the networks were trained or validated on {} of the pieces to score ({}{}): their \
                 figures would flatter them. Score another split, train on this dataset's split, \
                 or pass --allow-leakage to go on knowingly",
                leaked.len(),
                shown.join(", "),
                if leaked.len() > shown.len() {
                    ", …"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(leaked)
}

/// Fingertips only, thumb first.
fn tip_motion(hands: [Vec<[Vec3; 5]>; 2]) -> Motion {
    let [left, right] = hands.map(|h| h.into_iter().flatten().collect::<Vec<_>>());
    Motion::new(stage1::tip_joints().to_vec(), left, right).expect("five tips per frame")
}

/// The wrist and the fingertips.
fn wrist_motion(tips: [&[[Vec3; 5]]; 2], wrist: [&[Vec3]; 2]) -> Motion {
    let joints: Vec<Joint> = std::iter::once(Joint::WRIST)
        .chain(Finger::ALL.map(Joint::tip))
        .collect();
    let [left, right] = [0, 1].map(|h| {
        tips[h]
            .iter()
            .zip(wrist[h])
            .flat_map(|(t, w)| std::iter::once(*w).chain(t.iter().copied()))
            .collect::<Vec<_>>()
    });
    Motion::new(joints, left, right).expect("six joints per frame")
}

/// A hidden folder beside `out` holding one sub-folder per stage until the run succeeds.
struct Staging {
    dir: data_schema::staging::StagingFolder,
}

impl Staging {
    fn beside(out: &Path) -> Result<Staging, DataError> {
        Ok(Staging {
            dir: data_schema::staging::folder_beside(out, ".tipiano-synth-")?,
        })
    }

    fn dir(&self, label: &str) -> PathBuf {
        self.dir.path().join(label.replace(' ', "_"))
    }

    fn write(&self, label: String, piece: &PieceMeta, m: Motion) -> Result<(), DataError> {
        motion::write(
            &self.dir(&label).join(format!("{}.parquet", piece.piece_id)),
            &m,
        )
    }

    fn write_cascade(&self, piece: &PieceMeta, hands: &[HandMotion; 2]) -> Result<(), DataError> {
        let [l, r] = hands;
        self.write(
            "Stage 2.1".into(),
            piece,
            tip_motion([l.r1.clone(), r.r1.clone()]),
        )?;
        self.write(
            "Stage 2.2".into(),
            piece,
            tip_motion([l.r2.clone(), r.r2.clone()]),
        )?;
        self.write(
            "Stage 2.3".into(),
            piece,
            tip_motion([l.smoothed.clone(), r.smoothed.clone()]),
        )?;
        self.write(
            "Stage 3".into(),
            piece,
            wrist_motion([&l.smoothed, &r.smoothed], [&l.wrist, &r.wrist]),
        )
    }

    /// Writes Stage 4.1–4.3 and Stage 4.4, the last kept a hand ([`hand_kept::keep`]) with the
    /// bones the networks were given; returns what keeping it repaired.
    fn write_pose(
        &self,
        piece: &PieceMeta,
        anchors: &[HandMotion; 2],
        hands: &[pose::HandPose; 2],
        given: &pose::PoseInput,
        keys: &metrics::contact::ContactGeometry,
        fps: data_schema::units::FrameRate,
    ) -> Result<hand_kept::Repairs, DataError> {
        let [a, b] = anchors;
        let [l, r] = hands;
        let sub: [(&str, [&[[Vec3; 15]]; 2]); 3] = [
            ("Stage 4.1", [&l.first, &r.first]),
            ("Stage 4.2", [&l.refined, &r.refined]),
            ("Stage 4.3", [&l.smoothed, &r.smoothed]),
        ];
        let mut last = None;
        for (label, joints) in sub {
            let frames = [
                pose::full_frames(a, joints[0]),
                pose::full_frames(b, joints[1]),
            ];
            self.write(
                label.into(),
                piece,
                pose::motion_of([&frames[0], &frames[1]]),
            )?;
            last = Some(frames);
        }
        let [mut left, mut right] = last.expect("three sub-stages");
        let [pl, pr] = &given.inputs;
        let repairs = hand_kept::keep(
            [&mut left, &mut right],
            &given.bones,
            [&pl.mask, &pr.mask],
            keys,
            fps,
        );
        self.write("Stage 4.4".into(), piece, pose::motion_of([&left, &right]))?;
        Ok(repairs)
    }

    /// Moves the files of `label` into `out`, each by one rename.
    fn publish(&self, label: &str, out: &Path) -> Result<(), DataError> {
        data_schema::atomic::create_folder(out)?;
        let from = self.dir(label);
        self.dir.finish(|_| {
            let entries = std::fs::read_dir(&from).map_err(|e| DataError::file(&from, e))?;
            for entry in entries {
                let entry = entry.map_err(|e| DataError::file(&from, e))?;
                let to = out.join(entry.file_name());
                std::fs::rename(entry.path(), &to).map_err(|e| DataError::file(&to, e))?;
            }
            Ok(())
        })
    }
}
