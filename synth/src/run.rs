//! `tipiano synth`'s one call, [`run`]: the cascade over a split's pieces, a chunk of pieces at
//! a time, each piece's motion of every sub-stage scored in memory as soon as it exists
//! ([`crate::score`]) and written only where it is the output or asked for
//! ([`crate::staging`]).
//!
//! A pass ([`Pass`]) holds what every chunk shares (the music, the networks, the scorer, the
//! references); a chunk ([`Pass::chunk`]) runs Stage 1, Stages 2 and 3 and Stage 4 on its
//! pieces in batches, and then scores and writes each piece on its own thread
//! ([`Pass::piece`]).

use crate::guarantees::Masking;
use crate::hand_kept;
use crate::inputs::{self, FingeringFrom, HandInputs, Music, piece_inputs};
use crate::model::{self, Backend, Network};
use crate::score::{self, MethodRow, PieceReferences, PieceRow, PressSplit, RowOf, RowScores};
use crate::stage1;
use crate::stage2_3::{self, HandMotion, Models};
use crate::stage4::{self, HandPose, PoseModels};
use crate::staging::Staging;
use crate::{Stage, SubStage};
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::keyboard::Keyboard;
use data_schema::parallel::map_pieces;
use data_schema::tables::fingering::Choice;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::Motion;
use data_schema::units::FrameRate;
use data_schema::{DataError, Finger, Hand, Joint};
use fingering::method::Method;
use glam::Vec3;
use metrics::scorer::Scorer;
use metrics::skeleton::BONES;
use metrics::validity::{NamedPiece, ValidityReport};
use onnx::ModelStore;
use prior::Prior;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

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
    /// before ([`data_schema::durable::output::Output::SynthFolder`]).
    pub out: PathBuf,
    /// Replace the motion of a folder `synth` wrote before.
    pub force: bool,
    /// Also write every earlier sub-stage's motion, under `stages/` of `out` (one folder per
    /// [`SubStage::folder`]), for `metrics` or the viewer to read.
    pub keep_stages: bool,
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

impl SynthOptions {
    /// Stage 1 into `out`, driven by the dataset's best fingering, with the networks shipped
    /// with this program on tract, masked: what `tipiano synth` does when asked for nothing
    /// else.
    pub fn writing_to(out: PathBuf) -> SynthOptions {
        SynthOptions {
            stage: Stage::One,
            fingering: FingeringFrom::Dataset(Choice::Best),
            out,
            force: false,
            keep_stages: false,
            models: ModelStore::Shipped,
            backend: Backend::default(),
            masking: Masking::On,
            allow_leakage: false,
            embeddings: None,
        }
    }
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
    /// `allow_leakage`): their rows flatter the networks.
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
    pub validity: Option<ValidityReport>,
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
/// writes it to `options.out` and scores it and every earlier sub-stage beside the captured
/// motion. Everything is written to a staging folder first: on any error `out` is untouched.
///
/// With [`FingeringFrom::Notes`] the cascade runs twice, on the annotated fingering (`best`)
/// and on the method's, and the report holds both sets of rows, the method's labelled with its
/// name (`(auto)`: the paper's table sets Tipiano_auto beside Tipiano); `out` gets the
/// method's motion. `tick` is called once a piece each time.
///
/// `out` is claimed before any work ([`data_schema::durable::output::claim`]): never a dataset's own
/// folder, a folder of someone else's files, or one another command is writing; and it is
/// marked as `synth`'s ([`data_schema::durable::output::SYNTH_MARKER`]).
pub fn run(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &SynthOptions,
    tick: impl Fn() + Sync,
) -> Result<SynthReport, DataError> {
    let _claim = data_schema::durable::output::claim(
        &options.out,
        data_schema::durable::output::Output::SynthFolder,
        options.force,
        "tipiano synth",
    )?;
    let report = run_unclaimed(dataset, pieces, options, &tick)?;
    data_schema::durable::atomic::write_bytes_atomic(
        &options.out.join(data_schema::durable::output::SYNTH_MARKER),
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
        return run_pass(dataset, pieces, options, Passing::Alone, tick);
    };
    let annotated_options = SynthOptions {
        fingering: FingeringFrom::Dataset(Choice::Best),
        ..options.clone()
    };
    let annotated = run_pass(
        dataset,
        pieces,
        &annotated_options,
        Passing::Annotated,
        tick,
    )?;
    let mut auto = run_pass(dataset, pieces, options, Passing::Method(method), tick)?;
    auto.rows = annotated.rows.into_iter().chain(auto.rows).collect();
    auto.press_split = annotated
        .press_split
        .into_iter()
        .chain(auto.press_split)
        .collect();
    Ok(auto)
}

/// Which pass of [`run_unclaimed`] a run of the cascade is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Passing {
    /// The only one: written and scored, with the captured motion's row.
    Alone,
    /// The annotated fingering's, beside a method's: scored only, with the captured row.
    Annotated,
    /// A method's on the notes, after the annotated one: written, its rows named after the
    /// method, without a second captured row.
    Method(Method),
}

impl Passing {
    fn row(self, sub: SubStage) -> RowOf {
        match self {
            Passing::Method(method) => RowOf::Stage(sub, Some(method)),
            Passing::Alone | Passing::Annotated => RowOf::Stage(sub, None),
        }
    }
}

/// [`run`] with one fingering, as `passing` says.
fn run_pass(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &SynthOptions,
    passing: Passing,
    tick: &(impl Fn() + Sync),
) -> Result<SynthReport, DataError> {
    if pieces.is_empty() {
        return Err(DataError::invalid(
            dataset.splits_path(),
            "no pieces to synthesise: the split is empty",
        ));
    }
    let (prior_path, prior) = stage1_prior(dataset, options)?;
    let music = music(dataset, pieces, options)?;
    let models = match options.stage {
        Stage::One => None,
        _ => Some(Models::load(
            &options.models,
            options.backend,
            music.context_width(),
        )?),
    };
    let pose_models = match options.stage {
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
    let last = options.stage.last();
    let staging = match passing {
        Passing::Annotated => Staging::nothing(last),
        Passing::Alone | Passing::Method(_) => {
            Staging::beside(&options.out, last, options.keep_stages)?
        }
    };
    let captured = every_piece_has(dataset, pieces, &MotionSource::Captured);
    let reference = match dataset.reference_motion() {
        MotionSource::Captured if !captured => None,
        r => Some(r),
    };
    let rows: Vec<RowOf> = (captured && !matches!(passing, Passing::Method(_)))
        .then_some(RowOf::Captured)
        .into_iter()
        .chain(SubStage::up_to(options.stage).map(|s| passing.row(s)))
        .collect();
    // Every row is tested against Stage 1's.
    let baseline = rows
        .iter()
        .position(|r| *r == passing.row(SubStage::One))
        .expect("Stage 1 is always a row");
    let pass = Pass {
        options,
        scorer: Scorer::open(dataset)?,
        music,
        prior,
        keyboard: Keyboard::standard(),
        fps: dataset.info().fps,
        reference: reference.clone(),
        against_captured: captured,
        default_bones: pose_models.as_ref().map(|m| m.default_bones),
        rows,
        staging,
        passing,
    };
    let (mut models, mut pose_models) = (models, pose_models);
    let mut gathered = Gathered::new(pass.rows.len());
    for chunk in pieces.chunks(CHUNK) {
        pass.chunk(
            chunk,
            models.as_mut(),
            pose_models.as_mut(),
            &mut gathered,
            tick,
        )?;
    }
    pass.staging.publish(&options.out)?;
    let Gathered {
        rows: scores,
        split_first,
        split_last,
        pose,
        pose_change,
        validity,
    } = gathered;
    let reference_label = reference.as_ref().map(MotionSource::label);
    let rows = score::rows(
        pass.rows.iter().copied().zip(scores).collect(),
        baseline,
        reference_label.as_deref(),
    );
    let mut press_split = Vec::new();
    if reference.is_some() {
        press_split.push((passing.row(SubStage::One).label(), split_first));
        if options.stage != Stage::One {
            press_split.push((passing.row(SubStage::TipsSmoothed).label(), split_last));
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
        reference: reference_label,
        rows,
        press_split,
        pose: pose_models.as_ref().map(|_| PoseSummary {
            smoothing_change_mm: pose_change.mean_mm(),
            ..pose
        }),
        fingering: options.fingering,
        notes_fingering: pass.music.notes_fingering(pieces),
        validity: pass.default_bones.map(|_| {
            let motion = options.out.display().to_string();
            ValidityReport::pooled(motion, metrics::validity::THRESHOLDS, validity)
        }),
    })
}

/// The prior Stage 1 takes its fingertips from, and where it is: the dataset's own, or, for a
/// dataset without one (MIDI alone) at a stage with networks, the one they were trained with,
/// shipped beside them. (A build stopped after its commit is the dataset's.)
fn stage1_prior(dataset: &Dataset, options: &SynthOptions) -> Result<(PathBuf, Prior), DataError> {
    let own =
        data_schema::durable::paired::current(dataset.root(), data_schema::dataset::files::PRIOR)?;
    Ok(match options.stage {
        Stage::Two | Stage::Three | Stage::Four if !own.exists() => (
            options.models.path(data_schema::dataset::files::PRIOR),
            model::trained_prior(&options.models)?,
        ),
        _ => (dataset.prior_path(), Prior::read(&dataset.prior_path())?),
    })
}

/// The notes with the fingering `options` asks for, and the external embeddings where given.
fn music(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &SynthOptions,
) -> Result<Music, DataError> {
    let music = match options.fingering {
        FingeringFrom::Dataset(choice) => Music::read(dataset, choice)?,
        FingeringFrom::Notes(method) => Music::fingered(
            dataset,
            pieces,
            method.fingerer(&options.models, options.backend)?.as_mut(),
        )?,
    };
    let Some(path) = &options.embeddings else {
        return Ok(music);
    };
    if options.stage == Stage::One {
        return Err(DataError::invalid(
            path,
            "Stage 1 has no networks to give embeddings to: they are added to the context of \
             Stages 2, 3 and 4",
        )
        .decided_by(data_schema::Setting::Stage));
    }
    music.with_embeddings(&data_schema::tables::embeddings::read(path)?, pieces)
}

/// What every chunk of a pass shares.
struct Pass<'a> {
    options: &'a SynthOptions,
    scorer: Scorer<'a>,
    music: Music,
    prior: Prior,
    keyboard: Keyboard,
    fps: FrameRate,
    /// The motion the rows are measured against; `None` without one (a MIDI file alone).
    reference: Option<MotionSource>,
    /// Whether every piece has a captured motion, so rows are measured against it too.
    against_captured: bool,
    /// At Stage 4, the networks' hand, for a piece without a capture.
    default_bones: Option<[f32; BONES]>,
    /// The rows scored, in table order.
    rows: Vec<RowOf>,
    staging: Staging,
    passing: Passing,
}

/// What a pass has gathered so far, in piece order.
struct Gathered {
    /// Per row of [`Pass::rows`].
    rows: Vec<RowScores>,
    split_first: PressSplit,
    split_last: PressSplit,
    pose: PoseSummary,
    pose_change: stage4::SmoothingChange,
    validity: Vec<NamedPiece>,
}

impl Gathered {
    fn new(rows: usize) -> Gathered {
        Gathered {
            rows: (0..rows).map(|_| RowScores::default()).collect(),
            split_first: PressSplit::default(),
            split_last: PressSplit::default(),
            pose: PoseSummary::default(),
            pose_change: stage4::SmoothingChange::default(),
            validity: Vec::new(),
        }
    }
}

/// One piece's part of [`Gathered`].
struct PieceOutcome {
    rows: Vec<PieceRow>,
    repairs: Option<hand_kept::Repairs>,
    validity: Option<NamedPiece>,
}

/// Stage 4's output of one piece, with the bones it was given (left first).
struct Posed {
    hands: [HandPose; 2],
    bones: [[f32; BONES]; 2],
}

impl Pass<'_> {
    /// Runs the cascade on `chunk`, scores each of its pieces and writes what is kept.
    fn chunk(
        &self,
        chunk: &[PieceMeta],
        models: Option<&mut Models>,
        pose_models: Option<&mut PoseModels>,
        gathered: &mut Gathered,
        tick: &(impl Fn() + Sync),
    ) -> Result<(), DataError> {
        let inputs = map_pieces(chunk, |piece| {
            Ok::<_, DataError>(piece_inputs(
                &self.music,
                &self.prior,
                &self.keyboard,
                piece,
                self.fps,
            ))
        })?;
        let references = map_pieces(chunk, |piece| self.references(piece))?;
        let tips: Vec<Option<[Vec<[Vec3; 5]>; 2]>> = references
            .iter()
            .map(|r| r.reference.as_ref().map(reference_tips))
            .collect();
        for (input, truth) in inputs.iter().zip(&tips) {
            for (hand, truth) in input.iter().zip(truth.iter().flatten()) {
                for ((tips, mask), truth) in hand.tips.iter().zip(&hand.mask).zip(truth) {
                    gathered.split_first.add(tips, truth, mask);
                }
            }
        }
        let mut finished: Vec<[HandMotion; 2]> = Vec::new();
        if let Some(models) = models {
            let masking = self.options.masking;
            stage2_3::run(
                models,
                &inputs,
                self.fps,
                masking,
                &self.keyboard,
                |i, hands| {
                    if let Some(truth) = &tips[i] {
                        for (h, hand) in hands.iter().enumerate() {
                            for (t, tips) in hand.smoothed.iter().enumerate() {
                                gathered
                                    .split_last
                                    .add(tips, &truth[h][t], &inputs[i][h].mask[t]);
                            }
                        }
                    }
                    finished.push(hands);
                    Ok(())
                },
            )?;
        }
        let mut posed: Vec<Posed> = Vec::new();
        if let Some(pose_models) = pose_models {
            let bones: Vec<Option<[[f32; BONES]; 2]>> = references
                .iter()
                .map(|r| r.captured().and_then(stage4::pianist_bones))
                .collect();
            let given: Vec<stage4::PoseInput> = inputs
                .iter()
                .zip(&finished)
                .zip(&bones)
                .map(|((inputs, motion), bones)| stage4::PoseInput {
                    inputs,
                    motion,
                    bones: bones.unwrap_or([pose_models.default_bones; 2]),
                })
                .collect();
            let hands = stage4::run(pose_models, &given, self.fps)?;
            for ((hands, bones), given) in hands.into_iter().zip(&bones).zip(&given) {
                gathered.pose_change.add(&hands);
                match bones {
                    Some(_) => gathered.pose.bones_from_capture += 1,
                    None => gathered.pose.bones_default += 1,
                }
                posed.push(Posed {
                    hands,
                    bones: given.bones,
                });
            }
        }
        let indices: Vec<usize> = (0..chunk.len()).collect();
        let outcomes = map_pieces(&indices, |&i| {
            let outcome = self.piece(
                &chunk[i],
                &inputs[i],
                finished.get(i),
                posed.get(i),
                &references[i],
            );
            tick();
            outcome
        })?;
        for (piece, outcome) in chunk.iter().zip(outcomes) {
            for (row, scores) in gathered.rows.iter_mut().zip(outcome.rows) {
                row.push(scores);
            }
            if let Some(repairs) = outcome.repairs.filter(hand_kept::Repairs::any) {
                gathered.pose.repairs.push(PieceRepairs {
                    piece_id: piece.piece_id.to_string(),
                    repairs,
                });
            }
            gathered.validity.extend(outcome.validity);
        }
        Ok(())
    }

    /// The motions `piece`'s rows are measured against, each read once.
    fn references(&self, piece: &PieceMeta) -> Result<PieceReferences, DataError> {
        let dataset = self.scorer.dataset();
        let all: Vec<Joint> = Joint::all().collect();
        let reference = match &self.reference {
            Some(r) => Some(dataset.read_motion(r, piece, &all)?),
            None => None,
        };
        let reference_is_captured = self.reference == Some(MotionSource::Captured);
        // The capture gives the pianist's bones to whole hands (the captured row, Stage 4);
        // where it is the reference, `PieceReferences::captured` lends that.
        let wanted = self.against_captured || self.options.stage == Stage::Four;
        let held: Vec<_> = self.reference.iter().zip(&reference).collect();
        let captured = match wanted {
            true => dataset.captured_beside(piece, &held)?,
            false => None,
        };
        let captured = match captured {
            Some(Cow::Owned(read)) => Some(read),
            Some(Cow::Borrowed(_)) | None => None,
        };
        Ok(PieceReferences {
            reference,
            captured,
            reference_is_captured,
        })
    }

    /// Scores `piece`'s motion of every row and writes what is kept: Stage 1 from `input`,
    /// Stages 2 and 3 from `cascade`, Stage 4 from `posed`, each built when its turn comes
    /// and dropped once scored.
    fn piece(
        &self,
        piece: &PieceMeta,
        input: &[HandInputs; 2],
        cascade: Option<&[HandMotion; 2]>,
        posed: Option<&Posed>,
        references: &PieceReferences,
    ) -> Result<PieceOutcome, DataError> {
        let score = |row: RowOf, motion: &Motion| {
            PieceRow::score(
                &self.scorer,
                piece,
                row,
                motion,
                references,
                self.against_captured,
            )
        };
        let mut rows = Vec::with_capacity(self.rows.len());
        if self.rows.first() == Some(&RowOf::Captured) {
            let captured = references
                .captured()
                .expect("the captured row is asked only where every piece has a capture");
            rows.push(score(RowOf::Captured, captured));
        }
        let mut emit = |sub: SubStage, motion: &Motion| -> Result<(), DataError> {
            self.staging.keep(sub, piece, motion)?;
            rows.push(score(self.passing.row(sub), motion));
            Ok(())
        };
        let [left, right] = input;
        emit(
            SubStage::One,
            &tip_motion([left.tips.clone(), right.tips.clone()]),
        )?;
        let mut outcome = PieceOutcome {
            rows: Vec::new(),
            repairs: None,
            validity: None,
        };
        if let Some([l, r]) = cascade {
            emit(SubStage::R1, &tip_motion([l.r1.clone(), r.r1.clone()]))?;
            emit(SubStage::R2, &tip_motion([l.r2.clone(), r.r2.clone()]))?;
            let smoothed = tip_motion([l.smoothed.clone(), r.smoothed.clone()]);
            emit(SubStage::TipsSmoothed, &smoothed)?;
            if self.options.stage >= Stage::Three {
                let wrist = wrist_motion([&l.smoothed, &r.smoothed], [&l.wrist, &r.wrist]);
                emit(SubStage::Wrist, &wrist)?;
            }
        }
        if let (Some(anchors), Some(posed)) = (cascade, posed) {
            let [a, b] = anchors;
            let [l, r] = &posed.hands;
            let sub: [(SubStage, [&[[Vec3; 15]]; 2]); 3] = [
                (SubStage::Pose, [&l.first, &r.first]),
                (SubStage::PoseRefined, [&l.refined, &r.refined]),
                (SubStage::PoseSmoothed, [&l.smoothed, &r.smoothed]),
            ];
            let mut last = None;
            for (sub, joints) in sub {
                let frames = [
                    stage4::full_frames(a, joints[0]),
                    stage4::full_frames(b, joints[1]),
                ];
                emit(sub, &stage4::motion_of([&frames[0], &frames[1]]))?;
                last = Some(frames);
            }
            let [mut left, mut right] = last.expect("three sub-stages");
            let [pl, pr] = input;
            let repairs = hand_kept::keep(
                [&mut left, &mut right],
                &posed.bones,
                [&pl.mask, &pr.mask],
                self.scorer.geometry(),
                self.fps,
            );
            let kept = stage4::motion_of([&left, &right]);
            emit(SubStage::HandKept, &kept)?;
            outcome.repairs = Some(repairs);
            outcome.validity = Some(metrics::validity::piece_check(
                &self.scorer,
                piece,
                &kept,
                references.captured(),
                self.default_bones,
                &metrics::validity::THRESHOLDS,
            ));
        }
        outcome.rows = rows;
        Ok(outcome)
    }
}

/// Whether every piece of `pieces` has a motion file from `source`.
fn every_piece_has(dataset: &Dataset, pieces: &[PieceMeta], source: &MotionSource) -> bool {
    pieces
        .iter()
        .all(|p| source.path(dataset, &p.piece_id).exists())
}

/// The fingertips of both hands of a reference motion, per frame, thumb first.
fn reference_tips(m: &Motion) -> [Vec<[Vec3; 5]>; 2] {
    let tips = stage1::tip_joints();
    Hand::BOTH.map(|hand| {
        (0..m.n_frames())
            .map(|t| tips.map(|j| m.position(hand, t, j).unwrap_or(Vec3::NAN)))
            .collect()
    })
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
                 or ask to score them all the same",
                leaked.len(),
                shown.join(", "),
                if leaked.len() > shown.len() {
                    ", …"
                } else {
                    ""
                }
            ),
        )
        .decided_by(data_schema::Setting::AllowLeakage));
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
