//! Hand-motion synthesis from MIDI notes and fingering: the paper's cascade ([`Stage`], each
//! step a [`SubStage`]). Stage 1 puts the fingertips where the position prior says
//! ([`stage1`]); Stages 2 and 3 refine them and add the wrist through three networks run from
//! ONNX files ([`stage2_3`], [`model`]), with the geometric guarantees applied in Rust after
//! each ([`guarantees`]); Stage 4 places the 15 joints between Stage 3's wrist and fingertips,
//! which it keeps exactly, through two more ([`stage4`]), and then keeps the hand a hand
//! ([`hand_kept`]: bones within their lengths, the wrist and knuckles moved where a tip is
//! beyond its finger's reach, the hands apart), counting every repair with its time.
//! The output is a motion file per piece with the joints the stage has (the others absent),
//! which `metrics f1` and `metrics pose` read like any motion.
//!
//! `tipiano synth` is one call, [`run`] ([`mod@run`]): the asked stage's motion for a split's
//! pieces, each sub-stage scored in memory beside the captured motion as it is made
//! ([`score`], through [`metrics::scorer::Scorer`]); only the last is written, and the others
//! where asked ([`SynthOptions::keep_stages`], through [`staging`]). The networks' training
//! material comes from [`training`], which shares the inputs and windows with inference.
#![deny(missing_docs)]

pub mod features;
pub mod from_midi;
pub mod guarantees;
pub mod hand_kept;
pub mod inputs;
pub mod model;
pub mod run;
pub mod score;
pub mod stage1;
pub mod stage2_3;
pub mod stage4;
mod staging;
pub mod training;
pub mod window;

pub use run::{PieceRepairs, PoseSummary, SynthOptions, SynthReport, run};

/// A stage of the synthesis cascade.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
pub enum Stage {
    /// Statistical fingertips from notes, fingering and the position prior ([`stage1`]).
    One,
    /// Fingertips refined by R1 and R2 and smoothed ([`stage2_3`]).
    Two,
    /// Stage 2's fingertips and the wrist ([`stage2_3`]).
    Three,
    /// Stage 3's wrist and fingertips with the 15 joints between them: whole hands
    /// ([`stage4`], [`hand_kept`]).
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

    /// Its sub-stages, in cascade order: the rows `synth` scores it by.
    pub fn sub_stages(self) -> impl Iterator<Item = SubStage> {
        SubStage::ALL.into_iter().filter(move |s| s.stage() == self)
    }

    /// The sub-stage whose motion is the stage's output.
    pub fn last(self) -> SubStage {
        self.sub_stages()
            .last()
            .expect("every stage has a sub-stage")
    }
}

/// One step of the cascade whose motion `synth` scores, and writes where asked: each has a
/// row of the table, and a folder under `stages/` with `--keep-stages`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SubStage {
    /// The prior's fingertips ([`stage1`]).
    One,
    /// R1's fingertips.
    R1,
    /// R2's fingertips, conditioned on the MIDI context.
    R2,
    /// R2's fingertips smoothed ([`stage2_3::TIP_CUTOFF_HZ`]).
    TipsSmoothed,
    /// Stage 2's fingertips with the wrist.
    Wrist,
    /// The first pose network's whole hands.
    Pose,
    /// The second pose network's, refining the first's.
    PoseRefined,
    /// The joints' offsets from the anchors smoothed ([`stage4::POSE_CUTOFF_HZ`]).
    PoseSmoothed,
    /// The hands kept hands ([`hand_kept`]).
    HandKept,
}

impl SubStage {
    /// Every sub-stage, in cascade order.
    pub const ALL: [SubStage; 9] = [
        SubStage::One,
        SubStage::R1,
        SubStage::R2,
        SubStage::TipsSmoothed,
        SubStage::Wrist,
        SubStage::Pose,
        SubStage::PoseRefined,
        SubStage::PoseSmoothed,
        SubStage::HandKept,
    ];

    /// The stage it belongs to.
    pub fn stage(self) -> Stage {
        match self {
            SubStage::One => Stage::One,
            SubStage::R1 | SubStage::R2 | SubStage::TipsSmoothed => Stage::Two,
            SubStage::Wrist => Stage::Three,
            SubStage::Pose
            | SubStage::PoseRefined
            | SubStage::PoseSmoothed
            | SubStage::HandKept => Stage::Four,
        }
    }

    /// Its number as the paper writes it: `1`, `2.1`, `4.4`.
    pub fn number(self) -> &'static str {
        match self {
            SubStage::One => "1",
            SubStage::R1 => "2.1",
            SubStage::R2 => "2.2",
            SubStage::TipsSmoothed => "2.3",
            SubStage::Wrist => "3",
            SubStage::Pose => "4.1",
            SubStage::PoseRefined => "4.2",
            SubStage::PoseSmoothed => "4.3",
            SubStage::HandKept => "4.4",
        }
    }

    /// Its row label in tables: `Stage 2.1`.
    pub fn label(self) -> String {
        format!("Stage {}", self.number())
    }

    /// The folder its motion is kept in under `stages/` of the output: `stage-2.1`.
    pub fn folder(self) -> String {
        format!("stage-{}", self.number())
    }

    /// Every sub-stage up to and including `stage`'s last, in cascade order.
    pub fn up_to(stage: Stage) -> impl Iterator<Item = SubStage> {
        SubStage::ALL
            .into_iter()
            .take_while(move |s| s.stage() <= stage)
    }
}
