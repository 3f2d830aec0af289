//! The published ArGNN fingering networks (Ramoneda et al., ACM MM 2022), run from Rust: a
//! finger for every note of one hand from its pitches and onsets alone.
//!
//! The networks are the authors' pre-trained ones (MIT), exported by `python -m train.argnn`
//! (`models/argnn_{right,left}_{encoder,decoder}.onnx`, cards beside them); this runs them as
//! the reference runs them:
//!
//! - **The notes** of the hand in onset order (a chord's notes in the order given: ascending pitch
//!   for notes from MIDI, file order for a PIG file's), each numbered as the reference's loader
//!   numbers a spelled pitch (MIDI − 12). A left hand's notes are first mirrored into a right
//!   hand's (`reverse_hand`: the first note by the reference's table, each later one by the
//!   mirrored interval), then given to the left network.
//! - **The graph**: notes whose onsets lie within [`CHORD_S`] of their group's first are struck
//!   together (the reference compares onsets for equality; a performance's chords are spread by
//!   a few ms); edges `onset` (within a group, both ways), `next` (each note to every note of the
//!   next group), `next` reversed, and each note to itself.
//! - **The encoder** (three gated graph layers) runs once per stretch of at most [`WINDOW`]
//!   notes, given [`CONTEXT_GROUPS`] whole onset groups on each side: a layer passes information
//!   one group along the graph, so after three the codes of a stretch's notes are those of the
//!   whole piece, exactly, however long the piece (the edge matrix of a whole 5 000-note hand
//!   would be 400 MB).
//! - **The decoder** fingers the notes one by one, given each note's code and the previous
//!   finger, with beam search of width [`BEAM`] (scores renormalised by their maximum at each
//!   step, as the reference's `decode_with_beam_search`).
//!
//! Checked in the tests against the fingers PyTorch gives a committed input at export time, and
//! on Beringer's 34 studies against the reference's own figure (86.3 %).

use crate::planner::PlanNote;
use data_schema::{DataError, Finger, Hand};
use onnx::{Backend, ModelStore};
use ort::session::Session;
use ort::value::Tensor;
use std::path::PathBuf;

/// The reference's beam width.
pub const BEAM: usize = 10;
/// Notes starting within this of a group's first are struck together: 30 ms, the planner's
/// chord window.
pub const CHORD_S: f64 = 0.03;
/// The most notes encoded at once (besides their context).
pub const WINDOW: usize = 256;
/// Onset groups of context on each side of a stretch: one per graph layer.
pub const CONTEXT_GROUPS: usize = 3;
/// The width of a note's code.
const CODE: usize = 64;
/// A [`StepCost`] is shown this many of the notes just before the one it prices, sounding or
/// not: enough for the figure a note belongs to (three steps and the one to the note tell a
/// scale's seconds from an arpeggio's thirds, even at the turn at a figure's top).
pub const RECENT: usize = 4;

/// One hand's two graphs.
struct HandNetworks {
    encoder: Session,
    encoder_path: PathBuf,
    decoder: Session,
    decoder_path: PathBuf,
}

/// The two hands' networks, loaded once and run for any number of pieces.
pub struct ArGnn {
    /// Left, right.
    hands: [HandNetworks; 2],
}

/// Another judge in [`ArGnn::beam_weighed`]: what playing a note (the second argument) with a
/// finger (the third) costs, in nats, given the notes before it that matter, with the fingers
/// the sequence gave them ([`Before`]).
pub type StepCost<'a> = dyn Fn(&Before, &PlanNote, Finger) -> f64 + 'a;

/// What a [`StepCost`] is shown of the notes before the one it prices (in the networks' order),
/// each with the finger the sequence gave it; both empty for the first note.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Before<'a> {
    /// The [`RECENT`] notes just before it (fewer at the start), oldest first: the last is the
    /// previous note.
    pub recent: Vec<(&'a PlanNote, Finger)>,
    /// Every earlier note but the previous one still sounding at its onset
    /// ([`crate::planner::is_held`]), oldest first: a bass under a figure, a chord's notes.
    /// Those among [`Before::recent`] are in both.
    pub sounding: Vec<(&'a PlanNote, Finger)>,
    /// Every note before it, in the networks' order, without fingers: with [`Before::later`],
    /// the line on either side, to tell the stretch of a figure a note is in (whether the hand
    /// can play it where it stands).
    pub earlier: &'a [PlanNote],
    /// Every note after it, in the networks' order.
    pub later: &'a [PlanNote],
}

impl<'a> Before<'a> {
    /// Note `k` of `sorted` (in the networks' order) with the line on either side and no
    /// fingers shown: what a rule of the line's shape asks of it.
    pub fn line_only(sorted: &'a [PlanNote], k: usize) -> Before<'a> {
        Before {
            earlier: &sorted[..k],
            later: &sorted[k + 1..],
            ..Before::default()
        }
    }

    /// The note just before, with its finger.
    pub fn previous(&self) -> Option<(&'a PlanNote, Finger)> {
        self.recent.last().copied()
    }
}

/// A finger sequence the beam kept, with its score relative to the best (which scores 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// One finger per note, in the order the notes were given.
    pub fingers: Vec<Finger>,
    /// Its probability over the best candidate's.
    pub score: f32,
}

impl ArGnn {
    /// Loads the four graphs of `store` on `backend`, each checked against its card.
    pub fn load(store: &ModelStore, backend: Backend) -> Result<ArGnn, DataError> {
        let hand = |side: &str| -> Result<HandNetworks, DataError> {
            let open = |part: &str| -> Result<(Session, PathBuf), DataError> {
                let name = format!("argnn_{side}_{part}");
                let card = onnx::Card::read(store, &name)?;
                Ok((
                    card.open(store, backend)?,
                    store.path(&format!("{name}.onnx")),
                ))
            };
            let (encoder, encoder_path) = open("encoder")?;
            let (decoder, decoder_path) = open("decoder")?;
            Ok(HandNetworks {
                encoder,
                encoder_path,
                decoder,
                decoder_path,
            })
        };
        Ok(ArGnn {
            hands: [hand("left")?, hand("right")?],
        })
    }

    /// The fingers of `notes`, all played by `hand`, in their order: the beam's best.
    pub fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        Ok(self
            .beam(hand, notes, BEAM)?
            .into_iter()
            .next()
            .map_or_else(Vec::new, |c| c.fingers))
    }

    /// The candidates a beam of `width` keeps at the end, best first: the reference's search.
    pub fn beam(
        &mut self,
        hand: Hand,
        notes: &[PlanNote],
        width: usize,
    ) -> Result<Vec<Candidate>, DataError> {
        self.search(hand, notes, width, None)
    }

    /// [`ArGnn::beam`] with another judge in the search: each sequence's score is multiplied
    /// by e^−`cost(before, note, finger)` for each note it fingers ([`StepCost`]: `before`
    /// in the networks' order, with the sequence's fingers). The network is asked about the
    /// fingers each kept sequence has, so where the judge changes a finger the network's next
    /// guesses follow the change. [`Candidate::score`] includes the costs.
    ///
    /// A chord's notes (struck within [`CHORD_S`] of each other) go to the network lowest
    /// first, not in the order of their onsets a few milliseconds apart: so each chord note
    /// comes beside its neighbour on the keyboard, and a judge of one note after another sees
    /// the hand's order across the chord (a performance's left-hand chord struck top note last
    /// would otherwise have its thumb given away before the top note is reached).
    pub fn beam_weighed(
        &mut self,
        hand: Hand,
        notes: &[PlanNote],
        width: usize,
        cost: &StepCost,
    ) -> Result<Vec<Candidate>, DataError> {
        self.search(hand, notes, width, Some(cost))
    }

    /// The beam search of [`ArGnn::beam`] (no `judge`: the notes in the order given, nothing
    /// read back for a judge) and of [`ArGnn::beam_weighed`].
    fn search(
        &mut self,
        hand: Hand,
        notes: &[PlanNote],
        width: usize,
        judge: Option<&StepCost>,
    ) -> Result<Vec<Candidate>, DataError> {
        if notes.is_empty() {
            return Ok(vec![Candidate {
                fingers: Vec::new(),
                score: 1.0,
            }]);
        }
        let (order, groups) = match judge {
            Some(_) => judged_order(notes),
            None => grouped_order(notes),
        };
        let sorted: Vec<PlanNote> = order.iter().map(|&i| notes[i]).collect();
        let pitches = match hand {
            Hand::Right => sorted.iter().map(reference_pitch).collect(),
            Hand::Left => mirrored(&sorted.iter().map(reference_pitch).collect::<Vec<_>>()),
        };
        let networks = &mut self.hands[hand.index()];
        let codes = encode(networks, &pitches, &groups)?;
        let finger = |class: u8| {
            Finger::from_number(i64::from(class) + 1)
                .expect("the decoder's classes are five fingers")
        };
        let context = match judge {
            Some(_) => context(&sorted),
            None => vec![Vec::new(); sorted.len()],
        };
        let beams = decode(networks, &codes, width, &context, &|k, classes, class| {
            let Some(cost) = judge else { return 0.0 };
            let shown = classes.iter().map(|&c| finger(c));
            let before = before(&sorted, k, context[k].iter().copied().zip(shown));
            cost(&before, &sorted[k], finger(class))
        })?;
        // Back to the order the notes were given.
        Ok(beams
            .into_iter()
            .map(|beam| {
                let mut fingers = vec![Finger::Thumb; notes.len()];
                for (k, &i) in order.iter().enumerate() {
                    fingers[i] = finger(beam.classes[k]);
                }
                Candidate {
                    fingers,
                    score: beam.score,
                }
            })
            .collect())
    }
}

/// What `cost` charges along `fingers` (one per note of `notes`, in their order), each note
/// shown what [`ArGnn::beam_weighed`]'s search shows it: the total the search weighed that
/// fingering's probability by, in nats, to set one fingering of some notes against another.
pub fn weighed_cost(notes: &[PlanNote], fingers: &[Finger], cost: &StepCost) -> f64 {
    let (order, _) = judged_order(notes);
    let sorted: Vec<PlanNote> = order.iter().map(|&i| notes[i]).collect();
    let context = context(&sorted);
    (0..sorted.len())
        .map(|k| {
            let shown = context[k].iter().map(|&j| (j, fingers[order[j]]));
            cost(&before(&sorted, k, shown), &sorted[k], fingers[order[k]])
        })
        .sum()
}

/// `fingers` (one per note of `notes`, in their order) changed by `change`, which is given the
/// notes and their fingers in a judged search's order ([`judged_order`]), as its rules see them.
pub(crate) fn in_judged_order(
    notes: &[PlanNote],
    fingers: &mut [Finger],
    change: impl FnOnce(&[PlanNote], &mut [Finger]),
) {
    let (order, _) = judged_order(notes);
    let sorted: Vec<PlanNote> = order.iter().map(|&i| notes[i]).collect();
    let mut in_order: Vec<Finger> = order.iter().map(|&i| fingers[i]).collect();
    change(&sorted, &mut in_order);
    for (&i, finger) in order.iter().zip(in_order) {
        fingers[i] = finger;
    }
}

/// The networks' order of `notes` ([`onset_order`]), with each one's onset group.
fn grouped_order(notes: &[PlanNote]) -> (Vec<usize>, Vec<usize>) {
    let order = onset_order(notes);
    let groups = groups(&order.iter().map(|&i| notes[i]).collect::<Vec<_>>());
    (order, groups)
}

/// The order a judged search takes `notes` in ([`ArGnn::beam_weighed`]), with each one's
/// onset group: by onset, a chord's notes lowest first.
pub(crate) fn judged_order(notes: &[PlanNote]) -> (Vec<usize>, Vec<usize>) {
    let (mut order, groups) = grouped_order(notes);
    // Within each group (groups are runs of the onset order), lowest key first.
    let mut start = 0;
    while start < order.len() {
        let end = start + groups[start..].partition_point(|&g| g == groups[start]);
        order[start..end].sort_by_key(|&i| notes[i].key);
        start = end;
    }
    (order, groups)
}

/// What a [`StepCost`] is shown of note `k` of `sorted` (in the networks' order): `shown`,
/// its [`context`] with the fingers the sequence gave them.
fn before<'a>(
    sorted: &'a [PlanNote],
    k: usize,
    shown: impl Iterator<Item = (usize, Finger)>,
) -> Before<'a> {
    let mut before = Before::line_only(sorted, k);
    for (j, finger) in shown {
        let shown = (&sorted[j], finger);
        // `context` kept the older notes only where they sound; the recent ones are there
        // whether they sound or not.
        let recent = j + RECENT >= k;
        if recent {
            before.recent.push(shown);
        }
        if j + 1 < k && (!recent || crate::planner::is_held(&sorted[j], sorted[k].onset_s)) {
            before.sounding.push(shown);
        }
    }
    before
}

/// Per note of `sorted` (in the networks' order), the earlier notes a [`StepCost`] is shown
/// ([`Before`]), ascending: those still sounding at its onset, and the [`RECENT`] just before
/// it whether they sound or not.
fn context(sorted: &[PlanNote]) -> Vec<Vec<usize>> {
    let longest_s = sorted
        .iter()
        .map(|n| n.offset_s - n.onset_s)
        .fold(0.0, f64::max);
    (0..sorted.len())
        .map(|k| {
            let onset = sorted[k].onset_s;
            let mut out: Vec<usize> = (0..k.saturating_sub(RECENT))
                .rev()
                .take_while(|&j| sorted[j].onset_s >= onset - longest_s)
                .filter(|&j| crate::planner::is_held(&sorted[j], onset))
                .collect();
            out.reverse();
            out.extend(k.saturating_sub(RECENT)..k);
            out
        })
        .collect()
}

/// The order the networks take `notes` in: by onset, a chord's notes in the order given.
fn onset_order(notes: &[PlanNote]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..notes.len()).collect();
    order.sort_by(|&a, &b| notes[a].onset_s.total_cmp(&notes[b].onset_s));
    order
}

/// A note as the reference's loader numbers a spelled pitch: pitch class + 12 × octave, which is
/// MIDI − 12.
fn reference_pitch(n: &PlanNote) -> i64 {
    i64::from(n.key.midi()) - 12
}

/// A left hand's pitches as a right hand's: the reference's `reverse_hand` (the first note by
/// its table, pivoting about its octave of 60; each later one by the mirrored interval).
fn mirrored(pitches: &[i64]) -> Vec<i64> {
    const LEFT_TO_RIGHT: [i64; 12] = [16, 14, 12, 10, 8, 6, 4, 2, 0, -2, -4, -6];
    let mut out: Vec<i64> = Vec::with_capacity(pitches.len());
    for (k, &p) in pitches.iter().enumerate() {
        let next = match out.last() {
            None => {
                let octave = (p - 60).div_euclid(12);
                p + LEFT_TO_RIGHT[p.rem_euclid(12) as usize] - 2 * octave * 12 - 24
            }
            Some(&last) => last - (p - pitches[k - 1]),
        };
        out.push(next);
    }
    out
}

/// The group (onsets within [`CHORD_S`] of its first) of each of `sorted` (in onset order).
fn groups(sorted: &[PlanNote]) -> Vec<usize> {
    let mut out = Vec::with_capacity(sorted.len());
    let mut first = f64::NEG_INFINITY;
    let mut group = 0;
    for (k, n) in sorted.iter().enumerate() {
        if k > 0 && n.onset_s - first >= CHORD_S {
            group += 1;
        }
        if k == 0 || n.onset_s - first >= CHORD_S {
            first = n.onset_s;
        }
        out.push(group);
    }
    out
}

/// Each note's code (64 values), the encoder run over stretches of at most [`WINDOW`] notes with
/// [`CONTEXT_GROUPS`] groups of context on each side (see the module's doc).
fn encode(
    networks: &mut HandNetworks,
    pitches: &[i64],
    groups: &[usize],
) -> Result<Vec<[f32; CODE]>, DataError> {
    let n = pitches.len();
    let mut codes = vec![[0.0f32; CODE]; n];
    let mut start = 0;
    while start < n {
        let end = (start + WINDOW).min(n);
        let first_group = groups[start].saturating_sub(CONTEXT_GROUPS);
        let last_group = groups[end - 1] + CONTEXT_GROUPS;
        let from = groups.partition_point(|&g| g < first_group);
        let to = groups.partition_point(|&g| g <= last_group);
        let window = run_encoder(networks, &pitches[from..to], &groups[from..to])?;
        codes[start..end].copy_from_slice(&window[start - from..end - from]);
        start = end;
    }
    Ok(codes)
}

/// The encoder on one stretch of notes (`groups` its notes' groups, ascending).
fn run_encoder(
    networks: &mut HandNetworks,
    pitches: &[i64],
    groups: &[usize],
) -> Result<Vec<[f32; CODE]>, DataError> {
    let n = pitches.len();
    let path = networks.encoder_path.clone();
    let bad = |what: String| DataError::invalid(&path, what);
    // The embedding has 127 rows; a mirrored note far outside the keyboard is held to them.
    let index: Vec<i64> = pitches.iter().map(|&p| p.clamp(0, 126)).collect();
    let mut edges = vec![0.0f32; 4 * n * n];
    let at = |t: usize, i: usize, j: usize| (t * n + i) * n + j;
    for i in 0..n {
        edges[at(2, i, i)] = 1.0;
        for j in 0..n {
            if i != j && groups[i] == groups[j] {
                edges[at(0, i, j)] = 1.0;
            }
            if groups[j] == groups[i] + 1 {
                edges[at(1, i, j)] = 1.0;
                edges[at(3, j, i)] = 1.0;
            }
        }
    }
    let pitch =
        Tensor::from_array(([1, n], index)).map_err(|e| bad(format!("input `pitch`: {e}")))?;
    let edges = Tensor::from_array(([1, 4, n, n], edges))
        .map_err(|e| bad(format!("input `edges`: {e}")))?;
    let outputs = networks
        .encoder
        .run(ort::inputs!["pitch" => pitch, "edges" => edges])
        .map_err(|e| bad(format!("running it failed: {e}")))?;
    let (shape, data) = outputs["encoded"]
        .try_extract_tensor::<f32>()
        .map_err(|e| bad(format!("output `encoded`: {e}")))?;
    if shape.as_ref() != [1, n as i64, CODE as i64] {
        return Err(bad(format!(
            "output `encoded` has shape {shape:?}, expected [1, {n}, {CODE}]"
        )));
    }
    finite(data, &path, "encoded")?;
    Ok(data
        .chunks_exact(CODE)
        .map(|c| c.try_into().expect("64 values"))
        .collect())
}

/// Refuses a network output holding a value that is not finite.
fn finite(data: &[f32], path: &std::path::Path, name: &str) -> Result<(), DataError> {
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(DataError::invalid(
            path,
            format!(
                "output `{name}` holds {} at value {i}: the network's weights or inputs are broken",
                data[i]
            ),
        )),
    }
}

/// The classes of notes `wanted` (ascending, all before the current step) in the sequence
/// beam `beam` of the last step holds, read back through `steps` only as far as the first.
fn read_back(steps: &[Vec<Choice>], beam: usize, wanted: &[usize]) -> Vec<u8> {
    let mut out = vec![0u8; wanted.len()];
    let mut at = beam;
    let mut next = wanted.len();
    for t in (0..steps.len()).rev() {
        if next == 0 {
            break;
        }
        let choice = &steps[t][at];
        if wanted[next - 1] == t {
            next -= 1;
            out[next] = choice.class;
        }
        at = choice.parent;
    }
    out
}

/// A sequence the beam search kept at the end: a class 0–4 per note, and its score.
struct Beam {
    classes: Vec<u8>,
    score: f32,
}

/// One beam's last choice at one step: the beam of the step before it extends and the class it
/// chose. The sequences are read back from these at the end, so a step costs the beam's width,
/// not the notes so far.
struct Choice {
    parent: usize,
    class: u8,
}

/// One decoder step for `b` sequences at once: each given the note's `code`, its previous class
/// (5: none yet) and its LSTM state (`h`, `c`: `b` rows of [`CODE`]); each one's finger
/// probabilities and next state.
struct Step {
    probs: Vec<f32>,
    h: Vec<f32>,
    c: Vec<f32>,
}

fn step(
    networks: &mut HandNetworks,
    code: &[f32; CODE],
    previous: Vec<i64>,
    h: Vec<f32>,
    c: Vec<f32>,
) -> Result<Step, DataError> {
    let path = networks.decoder_path.clone();
    let bad = |what: String| DataError::invalid(&path, what);
    let b = previous.len();
    let encoded: Vec<f32> = (0..b).flat_map(|_| code.iter().copied()).collect();
    let tensor = |name: &str, data: Vec<f32>| {
        Tensor::from_array(([b, CODE], data)).map_err(|e| bad(format!("input `{name}`: {e}")))
    };
    let inputs = ort::inputs![
        "encoded" => tensor("encoded", encoded)?,
        "previous" => Tensor::from_array(([b], previous)).map_err(|e| bad(format!("input `previous`: {e}")))?,
        "h" => tensor("h", h)?,
        "c" => tensor("c", c)?,
    ];
    let outputs = networks
        .decoder
        .run(inputs)
        .map_err(|e| bad(format!("running it failed: {e}")))?;
    let take = |name: &str, wide: usize| -> Result<Vec<f32>, DataError> {
        let (shape, data) = outputs[name]
            .try_extract_tensor::<f32>()
            .map_err(|e| bad(format!("output `{name}`: {e}")))?;
        if shape.as_ref() != [b as i64, wide as i64] {
            return Err(bad(format!(
                "output `{name}` has shape {shape:?}, expected [{b}, {wide}]"
            )));
        }
        finite(data, &path, name)?;
        Ok(data.to_vec())
    };
    Ok(Step {
        probs: take("probs", 5)?,
        h: take("h_out", CODE)?,
        c: take("c_out", CODE)?,
    })
}

/// Beam search over the notes' `codes`, as the reference's: a beam scores the product of its
/// probabilities, renormalised by the best at each step; the beams kept at the end, best first.
/// Each choice's probability is also multiplied by e^−`cost(k, classes, class)` (note `k`; the
/// beam's classes for the notes `context[k]` names, ascending earlier notes): with no cost, the
/// reference's. Scores are kept as logarithms (f64): a cost of a few hundred nats, a veto,
/// would turn a product of f32 probabilities into 0 and every vetoed choice into a tie.
fn decode(
    networks: &mut HandNetworks,
    codes: &[[f32; CODE]],
    width: usize,
    context: &[Vec<usize>],
    cost: &dyn Fn(usize, &[u8], u8) -> f64,
) -> Result<Vec<Beam>, DataError> {
    // Per step, the choices of the beams kept; the current beams are the last step's.
    let mut steps: Vec<Vec<Choice>> = Vec::with_capacity(codes.len());
    // ln of each beam's score over the best's.
    let mut scores = vec![0.0f64];
    // The beams' LSTM states, one row of CODE values each.
    let mut h = vec![0.0f32; CODE];
    let mut c = vec![0.0f32; CODE];
    for (k, code) in codes.iter().enumerate() {
        let b = scores.len();
        // Per beam, its classes of the notes the cost is shown (the last: the previous note's).
        let classes: Vec<Vec<u8>> = (0..b)
            .map(|beam| read_back(&steps, beam, &context[k]))
            .collect();
        // The decoder's "no finger yet" is class 5.
        let previous = match steps.last() {
            None => vec![5],
            Some(last) => last.iter().map(|choice| i64::from(choice.class)).collect(),
        };
        let out = step(networks, code, previous, h, c)?;
        // Every beam's every finger, best first (ties in the order of their index).
        let mut flat: Vec<(usize, f64)> = (0..b * 5)
            .map(|i| {
                let p = f64::from(out.probs[i]).ln();
                (
                    i,
                    scores[i / 5] + p - cost(k, &classes[i / 5], (i % 5) as u8),
                )
            })
            .collect();
        flat.sort_by(|x, y| y.1.total_cmp(&x.1));
        flat.truncate(width);
        let best = flat.first().map_or(0.0, |&(_, s)| s);
        let mut next_h = Vec::with_capacity(flat.len() * CODE);
        let mut next_c = Vec::with_capacity(flat.len() * CODE);
        let mut choices = Vec::with_capacity(flat.len());
        scores.clear();
        for &(i, s) in &flat {
            let parent = i / 5;
            choices.push(Choice {
                parent,
                class: (i % 5) as u8,
            });
            scores.push(s - best);
            next_h.extend_from_slice(&out.h[parent * CODE..(parent + 1) * CODE]);
            next_c.extend_from_slice(&out.c[parent * CODE..(parent + 1) * CODE]);
        }
        steps.push(choices);
        h = next_h;
        c = next_c;
    }
    // Each kept beam read back from its last choice to its first.
    Ok(scores
        .iter()
        .enumerate()
        .map(|(kept, &score)| {
            let mut classes = vec![0u8; steps.len()];
            let mut at = kept;
            for (k, choices) in steps.iter().enumerate().rev() {
                let choice = &choices[at];
                classes[k] = choice.class;
                at = choice.parent;
            }
            Beam {
                classes,
                score: score.exp() as f32,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_left_hand_is_mirrored_as_the_reference_mirrors_it() {
        // The reference's first_note_symmetric(…, 'left') and reverse_hand, on reference pitches:
        // C3 (36) maps to 36 + 16 - 2·(-2)·12 - 24 = 76; each later note by the mirrored interval.
        assert_eq!(mirrored(&[36, 40, 43, 48]), vec![76, 72, 69, 64]);
        // Black keys stay black, white keys white, whichever note comes first.
        let black = |p: i64| [1, 3, 6, 8, 10].contains(&p.rem_euclid(12));
        for p in 0..128 {
            assert_eq!(black(p), black(mirrored(&[p])[0]), "{p}");
        }
    }

    #[test]
    fn a_fingering_is_weighed_as_the_search_weighed_it() {
        use std::cell::RefCell;
        // A bass held under a figure, and a chord given top note first: what the judge is
        // shown of each note (its key and finger, the recent and sounding notes with theirs)
        // along the search's own best sequence, and along the same fingering weighed after.
        let note = |midi: i64, onset_s: f64, offset_s: f64| PlanNote {
            key: data_schema::Key::from_midi(midi).unwrap(),
            onset_s,
            offset_s,
        };
        let notes = [
            note(48, 0.0, 2.0),
            note(64, 0.25, 0.5),
            note(67, 0.5, 0.75),
            note(72, 0.75, 1.0),
            note(67, 1.0, 1.25),
            note(76, 1.5, 2.0),
            note(72, 1.5, 2.0),
            note(64, 2.25, 2.5),
        ];
        type Shown = (u8, Finger, Vec<(u8, Finger)>, Vec<(u8, Finger)>);
        let log: RefCell<Vec<Shown>> = RefCell::new(Vec::new());
        let keys = |shown: &[(&PlanNote, Finger)]| -> Vec<(u8, Finger)> {
            shown.iter().map(|(n, f)| (n.key.midi(), *f)).collect()
        };
        let judge = |before: &Before, note: &PlanNote, finger: Finger| {
            let shown = (
                note.key.midi(),
                finger,
                keys(&before.recent),
                keys(&before.sounding),
            );
            log.borrow_mut().push(shown);
            f64::from(finger.number()) * 0.1
        };
        let store = ModelStore::chosen(None);
        let mut argnn = ArGnn::load(&store, Backend::Tract).unwrap();
        let best = argnn.beam_weighed(Hand::Right, &notes, 1, &judge).unwrap();
        let fingers = best[0].fingers.clone();
        let searched = std::mem::take(&mut *log.borrow_mut());
        let total = weighed_cost(&notes, &fingers, &judge);
        let weighed = std::mem::take(&mut *log.borrow_mut());
        let expected: f64 = fingers.iter().map(|f| f64::from(f.number()) * 0.1).sum();
        assert!((total - expected).abs() < 1e-9);
        // With one sequence kept, the search asks the five fingers of each note in turn, each
        // shown that sequence: the call of the finger it kept is the one weighed after.
        assert_eq!(searched.len(), 5 * notes.len());
        assert_eq!(weighed.len(), notes.len());
        for (asked, shown) in searched.chunks(5).zip(&weighed) {
            assert!(asked.contains(shown), "{shown:?} not among {asked:?}");
        }
        // The held bass is shown to the notes over it, the chord's lower note before its upper.
        assert!(
            weighed
                .iter()
                .any(|(_, _, _, sounding)| sounding.iter().any(|s| s.0 == 48))
        );
        let order: Vec<u8> = weighed.iter().map(|w| w.0).collect();
        assert_eq!(order, vec![48, 64, 67, 72, 67, 72, 76, 64]);
    }

    #[test]
    fn windows_with_three_groups_of_context_encode_as_the_whole_hand_does() {
        let store = ModelStore::chosen(None);
        let mut argnn = ArGnn::load(&store, Backend::Tract).unwrap();
        let networks = &mut argnn.hands[Hand::Right.index()];
        // 700 notes (2 windows and a part), chords of three every seventh group.
        let mut pitches = Vec::new();
        let mut groups = Vec::new();
        for g in 0..560 {
            let root = 48 + (g * 5 % 24) as i64;
            let chord: &[i64] = if g % 7 == 0 { &[0, 4, 7] } else { &[0] };
            for c in chord {
                pitches.push(root + c);
                groups.push(g);
            }
        }
        assert!(pitches.len() > 2 * WINDOW);
        let windowed = encode(networks, &pitches, &groups).unwrap();
        let whole = run_encoder(networks, &pitches, &groups).unwrap();
        let worst = windowed
            .iter()
            .flatten()
            .zip(whole.iter().flatten())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            worst < 1e-4,
            "windowed codes differ from the whole hand's by {worst}"
        );
        // Cut without the context, the codes at a window's edge are not the same: the
        // context is what makes them exact.
        let cut = run_encoder(networks, &pitches[..WINDOW], &groups[..WINDOW]).unwrap();
        let edge = (0..CODE)
            .map(|i| (cut[WINDOW - 1][i] - whole[WINDOW - 1][i]).abs())
            .fold(0.0f32, f32::max);
        assert!(edge > 1e-3, "{edge}");
    }

    #[test]
    fn notes_struck_within_the_chord_window_are_one_group() {
        let note = |t: f64| PlanNote {
            key: data_schema::Key::C4,
            onset_s: t,
            offset_s: t + 0.1,
        };
        let notes = [
            note(0.0),
            note(0.01),
            note(0.029),
            note(0.2),
            note(0.5),
            note(0.52),
        ];
        assert_eq!(groups(&notes), vec![0, 0, 0, 1, 2, 2]);
    }
}
