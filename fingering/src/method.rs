//! The ways to finger a hand's notes from the notes alone, behind one small trait: the planner
//! (Parncutt's biomechanics, [`crate::planner`]), the published ArGNN networks
//! ([`crate::argnn`]), and `auto`, the two combined ([`Auto`]).

use crate::Agreement;
use crate::argnn::ArGnn;
use crate::planner::{self, PlanNote, Rules};
use crate::repair::{self, Repair};
use data_schema::{DataError, Finger, Hand, PerHand};
use onnx::{Backend, ModelStore};
use std::path::PathBuf;

/// Which way of fingering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The best combination of the others ([`Auto`]).
    Auto,
    /// The planner alone.
    Planner,
    /// ArGNN alone, as its authors decode it.
    Argnn,
}

impl Method {
    /// Every method, `auto` first.
    pub const ALL: [Method; 3] = [Method::Auto, Method::Planner, Method::Argnn];

    /// `auto`, `planner` or `argnn`.
    pub fn parse(text: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.as_str() == text)
    }

    /// Its name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Planner => "planner",
            Method::Argnn => "argnn",
        }
    }

    /// A fingerer of this method; ArGNN's networks come from `store`, run on `backend`.
    pub fn fingerer(
        self,
        store: &ModelStore,
        backend: Backend,
    ) -> Result<Box<dyn Fingerer>, DataError> {
        Ok(match self {
            Method::Planner => Box::new(Planner),
            Method::Argnn => Box::new(ArGnn::load(store, backend)?),
            Method::Auto => Box::new(Auto {
                networks: ArGnn::load(store, backend)?,
            }),
        })
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Fingers one hand's notes.
pub trait Fingerer {
    /// A finger for each of `notes` (all played by `hand`), in their order, as the method
    /// gives it.
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError>;

    /// [`Fingerer::finger`] made playable ([`repair`]): what every user of a method gets.
    fn finger_playably(
        &mut self,
        hand: Hand,
        notes: &[PlanNote],
    ) -> Result<(Vec<Finger>, Repair), DataError> {
        let mut fingers = self.finger(hand, notes)?;
        let repair = repair::repair(hand, notes, &mut fingers);
        Ok((fingers, repair))
    }
}

/// The planner with every rule.
pub struct Planner;

impl Fingerer for Planner {
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        Ok(planner::plan(hand, notes))
    }
}

impl Fingerer for ArGnn {
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        ArGnn::finger(self, hand, notes)
    }
}

/// ArGNN and the planner combined: the fingering of least cost where a note's cost is
/// [`AUTO_WEIGHT`] × the network's surprise at its finger (−ln of the probability the network
/// gives it, along its own best sequence) and a transition's is what the hand cannot do
/// ([`Rules::Physical`]: a finger on a key still held, a finger moving legato to another key,
/// keys beyond their fingers' practical span). The network decides what a pianist would choose;
/// the hand vetoes what no pianist can play.
///
/// Chosen on a development set of our own (`bench/fingering_dev/`: arpeggios and Hanon's first
/// exercise with the fingerings piano methods teach), never on the test fixtures: there ArGNN
/// alone matches 77.7 % of the notes, the planner 68.5 %, this 78.1 %; weighing the planner's
/// every rule instead (Parncutt's comfort, weak fingers, crossings) did worse at every weight
/// (72–76 %), its preference of 1-2-4 over 1-2-3 for a triad breaking the right hand's
/// arpeggios (fingering/README.md has the figures).
pub struct Auto {
    networks: ArGnn,
}

/// How many points of the physical cost one nat of the network's surprise is worth: chosen on
/// the development set among 1, 3 and 10 (69.5, 77.4 and 78.1 %).
pub const AUTO_WEIGHT: f64 = 10.0;

impl Fingerer for Auto {
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        let probabilities = self.networks.probabilities(hand, notes)?;
        Ok(planner::plan_preferring(
            hand,
            notes,
            Rules::Physical,
            &|note, finger| {
                let p = f64::from(probabilities[note][usize::from(finger.number() - 1)]);
                -AUTO_WEIGHT * p.max(1e-9).ln()
            },
        ))
    }
}

/// A method's fingering of some notes against a reference's.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Judged {
    /// How often the fingering (repaired) is the reference's: per hand and both.
    pub agreement: PerHand<Agreement>,
    /// What the repair did.
    pub repair: Repair,
}

/// Fingers the notes of each PIG file with `fingerer` (made playable) and counts how often it
/// gives the file's finger (the general match rate of the PIG literature), file by file.
pub fn agreement_with_pig(
    files: &[PathBuf],
    fingerer: &mut dyn Fingerer,
) -> Result<Vec<(PathBuf, Judged)>, DataError> {
    files
        .iter()
        .map(|path| {
            let notes: Vec<_> = import::pig::read(path)?
                .iter()
                .map(|n| (n.hand, PlanNote::from(n), n.finger))
                .collect();
            Ok((path.clone(), agreement(&notes, fingerer)?))
        })
        .collect()
}

/// Fingers each hand of `notes` (`(hand, note, reference finger)`) with `fingerer` (made
/// playable) and counts the agreement with the reference, per hand and for both.
pub fn agreement(
    notes: &[(Hand, PlanNote, Finger)],
    fingerer: &mut dyn Fingerer,
) -> Result<Judged, DataError> {
    let mut per = [Agreement::default(); 2];
    let mut repairs = Repair::default();
    for hand in Hand::BOTH {
        let mine: Vec<&(Hand, PlanNote, Finger)> = notes.iter().filter(|n| n.0 == hand).collect();
        let plain: Vec<PlanNote> = mine.iter().map(|n| n.1).collect();
        let (fingers, repair) = fingerer.finger_playably(hand, &plain)?;
        repairs.add(repair);
        per[hand.index()] = Agreement {
            matched: fingers
                .iter()
                .zip(&mine)
                .filter(|(f, n)| **f == n.2)
                .count(),
            notes: mine.len(),
        };
    }
    let [left, right] = per;
    let mut both = left;
    both.add(right);
    Ok(Judged {
        agreement: PerHand { left, right, both },
        repair: repairs,
    })
}
