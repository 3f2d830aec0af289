//! Gesture boundaries from motion: when each hand is placed on the keys and lifted off.
//!
//! The signal is the height of a hand's lowest fingertip above the white-key tops. A hand is
//! *placed* once that stays below [`ON_Z`] for [`MIN_ON_S`], and *lifted* once it stays above
//! [`OFF_Z`] for [`MIN_OFF_S`]: two thresholds (hysteresis) so that capture jitter around one
//! of them does not chop a gesture up, and minimum durations so that a finger dipping for a
//! moment is not a gesture. Gestures closer than [`MIN_GAP_S`] are merged.

use data_schema::PieceId;
use data_schema::dataset::MotionSource;
use data_schema::tables::boundaries::Gesture;
use data_schema::tables::fingering::Source;
use data_schema::tables::motion::Motion;
use data_schema::units::{FrameRate, mm_to_m};
use data_schema::{Finger, Hand, Joint, PerHand};

/// Below this the hand is on the keys (a resting fingertip hovers ~14 mm up), metres.
pub const ON_Z: f32 = mm_to_m(25.0);
/// Above this the hand has left the keys, metres.
pub const OFF_Z: f32 = mm_to_m(32.0);
/// How long the hand must stay low to count as placed, seconds.
pub const MIN_ON_S: f64 = 0.10;
/// How long it must stay high to count as lifted, seconds.
pub const MIN_OFF_S: f64 = 0.10;
/// Gestures separated by less than this are one, seconds.
pub const MIN_GAP_S: f64 = 0.20;
/// Boundary events match when this many frames apart or fewer (the tolerance).
pub const TOLERANCE_FRAMES: i64 = 15;

/// The gestures `(placed, lifted)` of `hand` in frames, from the lowest-tip height.
pub fn detect_frames(motion: &Motion, hand: Hand, fps: FrameRate) -> Vec<(usize, usize)> {
    let slots: Vec<usize> = Finger::ALL
        .iter()
        .filter_map(|&f| motion.slot(Joint::tip(f)))
        .collect();
    let n = motion.n_frames();
    let low: Vec<f32> = (0..n)
        .map(|t| {
            let frame = motion.frame(hand, t);
            slots
                .iter()
                .map(|&s| frame[s].z)
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    let frames = |s: f64| ((s * fps.fps()).round() as usize).max(1);
    let (min_on, min_off, min_gap) = (frames(MIN_ON_S), frames(MIN_OFF_S), frames(MIN_GAP_S));
    let mut gestures: Vec<(usize, usize)> = Vec::new();
    let mut on_since: Option<usize> = None;
    let mut run = 0usize;
    let mut t = 0;
    while t < n {
        match on_since {
            None => {
                run = if low[t] < ON_Z { run + 1 } else { 0 };
                if run >= min_on {
                    on_since = Some(t + 1 - run);
                    run = 0;
                }
            }
            Some(start) => {
                run = if low[t] > OFF_Z { run + 1 } else { 0 };
                if run >= min_off {
                    gestures.push((start, t + 1 - run));
                    on_since = None;
                    run = 0;
                }
            }
        }
        t += 1;
    }
    if let Some(start) = on_since {
        gestures.push((start, n));
    }
    let mut merged: Vec<(usize, usize)> = Vec::new();
    for g in gestures {
        match merged.last_mut() {
            Some(last) if g.0 - last.1 < min_gap => last.1 = g.1,
            _ => merged.push(g),
        }
    }
    merged
}

/// The detected gestures of both hands of a piece, as table rows (`source = rule`).
pub fn detect(piece: &PieceId, motion: &Motion, fps: FrameRate) -> Vec<Gesture> {
    Hand::BOTH
        .into_iter()
        .flat_map(|hand| {
            detect_frames(motion, hand, fps)
                .into_iter()
                .enumerate()
                .map(move |(i, (a, b))| Gesture {
                    piece_id: piece.clone(),
                    hand,
                    gesture: i as u32,
                    placed_s: fps.time_of(a as u32),
                    lifted_s: fps.time_of(b as u32),
                    source: Source::Rule,
                })
        })
        .collect()
}

/// Boundary events matched within [`TOLERANCE_FRAMES`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct EventTally {
    /// Detected events matched to a true one.
    pub matched: usize,
    /// Detected events.
    pub detected: usize,
    /// True events.
    pub truth: usize,
}

impl EventTally {
    /// Adds another tally.
    pub fn add(&mut self, other: EventTally) {
        self.matched += other.matched;
        self.detected += other.detected;
        self.truth += other.truth;
    }

    /// Precision, recall, F1 (`None` where undefined).
    pub fn prf(&self) -> (Option<f64>, Option<f64>, Option<f64>) {
        let ratio = |a: usize, b: usize| (b > 0).then(|| a as f64 / b as f64);
        let p = ratio(self.matched, self.detected);
        let r = ratio(self.matched, self.truth);
        let f = match (p, r) {
            (Some(p), Some(r)) if p + r > 0.0 => Some(2.0 * p * r / (p + r)),
            (Some(_), Some(_)) => Some(0.0),
            _ => None,
        };
        (p, r, f)
    }
}

/// Matches detected against true events (frame numbers, ascending), each used once, nearest
/// first in time order.
pub fn match_events(detected: &[i64], truth: &[i64]) -> EventTally {
    let mut used = vec![false; truth.len()];
    let mut matched = 0;
    for &d in detected {
        let best = truth
            .iter()
            .enumerate()
            .filter(|&(i, &t)| !used[i] && (t - d).abs() <= TOLERANCE_FRAMES)
            .min_by_key(|&(_, &t)| (t - d).abs());
        if let Some((i, _)) = best {
            used[i] = true;
            matched += 1;
        }
    }
    EventTally {
        matched,
        detected: detected.len(),
        truth: truth.len(),
    }
}

/// The two kinds of boundary event: a hand placed on the keys, a hand lifted off them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Events<T> {
    /// Hand placed on the keys.
    pub placed: T,
    /// Hand lifted off them.
    pub lifted: T,
}

impl Events<EventTally> {
    /// Both kinds together.
    pub fn all(&self) -> EventTally {
        let mut all = self.placed;
        all.add(self.lifted);
        all
    }

    fn add(&mut self, other: Events<EventTally>) {
        self.placed.add(other.placed);
        self.lifted.add(other.lifted);
    }
}

/// Placed and lifted events of `gestures` (of one piece and hand) in frames.
pub fn events(gestures: &[&Gesture], fps: FrameRate) -> Events<Vec<i64>> {
    let at = |s: f64| (s * fps.fps()).round() as i64;
    Events {
        placed: gestures.iter().map(|g| at(g.placed_s)).collect(),
        lifted: gestures.iter().map(|g| at(g.lifted_s)).collect(),
    }
}

/// Detects the gestures of every piece of `pieces` from its captured motion.
pub fn detect_dataset(
    dataset: &data_schema::dataset::Dataset,
    pieces: &[data_schema::tables::metadata::PieceMeta],
    tick: impl Fn() + Sync,
) -> Result<Vec<Gesture>, data_schema::DataError> {
    let fps = dataset.info().fps;
    let per_piece = data_schema::parallel::map_pieces(pieces, |piece| {
        let motion = dataset.read_motion(&MotionSource::Captured, piece, &Joint::fingertips())?;
        tick();
        Ok(detect(&piece.piece_id, &motion, fps))
    })?;
    Ok(per_piece.into_iter().flatten().collect())
}

/// Placed and lifted events of `detected` against `truth`, per hand and for both, over every
/// piece.
pub fn score(
    detected: &[Gesture],
    truth: &[Gesture],
    fps: FrameRate,
) -> PerHand<Events<EventTally>> {
    use std::collections::BTreeMap;
    /// One piece and hand's gestures: detected, true.
    type Pair<'a> = (Vec<&'a Gesture>, Vec<&'a Gesture>);
    let mut groups: BTreeMap<(&PieceId, Hand), Pair> = BTreeMap::new();
    for g in detected {
        groups.entry((&g.piece_id, g.hand)).or_default().0.push(g);
    }
    for g in truth {
        groups.entry((&g.piece_id, g.hand)).or_default().1.push(g);
    }
    let mut tallies = PerHand::<Events<EventTally>>::default();
    for ((_, hand), (d, t)) in &groups {
        let (de, te) = (events(d, fps), events(t, fps));
        let found = Events {
            placed: match_events(&de.placed, &te.placed),
            lifted: match_events(&de.lifted, &te.lifted),
        };
        match hand {
            Hand::Left => tallies.left.add(found),
            Hand::Right => tallies.right.add(found),
        }
        tallies.both.add(found);
    }
    tallies
}

/// Writes `detected` into `boundaries.parquet` (atomically), keeping every piece and hand a
/// reviewer has decided (`source = human`) exactly as it is.
pub fn merge(
    dataset: &data_schema::dataset::Dataset,
    _lock: &data_schema::durable::lock::WriteLock,
    detected: Vec<Gesture>,
) -> Result<usize, data_schema::DataError> {
    use data_schema::tables::boundaries;
    use std::collections::HashSet;
    let path = dataset.boundaries_path();
    let old = if path.exists() {
        boundaries::read(&path)?
    } else {
        Vec::new()
    };
    let reviewed: HashSet<(PieceId, Hand)> = old
        .iter()
        .filter(|g| g.source == Source::Human)
        .map(|g| (g.piece_id.clone(), g.hand))
        .collect();
    let mut rows: Vec<Gesture> = old
        .into_iter()
        .filter(|g| g.source == Source::Human)
        .collect();
    let kept = rows.len();
    rows.extend(
        detected
            .into_iter()
            .filter(|g| !reviewed.contains(&(g.piece_id.clone(), g.hand))),
    );
    rows.sort_by(|a, b| {
        (&a.piece_id, a.hand.index(), a.gesture).cmp(&(&b.piece_id, b.hand.index(), b.gesture))
    });
    boundaries::write(&path, &rows)?;
    Ok(kept)
}

/// What `annot boundaries` did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BoundaryReport {
    /// F1 of every boundary event of both hands, where the dataset has the truth.
    pub f1: Option<f64>,
    /// Gestures detected.
    pub gestures: usize,
    /// Reviewed (`source = human`) gestures kept as they were.
    pub kept_human: usize,
    /// Lifted events of both hands against the truth.
    pub lifted: Option<EventTally>,
    /// Placed and lifted events per hand against the truth.
    pub per_hand: Option<PerHand<Events<EventTally>>>,
    /// Placed events of both hands against the truth.
    pub placed: Option<EventTally>,
    /// `boundaries.parquet`.
    #[serde(skip)]
    pub wrote: std::path::PathBuf,
}

/// Detects the gestures of `pieces`, scores them against the truth where the dataset has it,
/// and merges them into `boundaries.parquet` ([`merge`]).
pub fn run(
    dataset: &data_schema::dataset::Dataset,
    lock: &data_schema::durable::lock::WriteLock,
    pieces: &[data_schema::tables::metadata::PieceMeta],
    tick: impl Fn() + Sync,
) -> Result<BoundaryReport, data_schema::DataError> {
    let detected = detect_dataset(dataset, pieces, tick)?;
    let truth_path = dataset.truth_boundaries_path();
    let per_hand = if truth_path.exists() {
        let truth = data_schema::tables::boundaries::read(&truth_path)?;
        Some(score(&detected, &truth, dataset.info().fps))
    } else {
        None
    };
    let gestures = detected.len();
    let kept_human = merge(dataset, lock, detected)?;
    Ok(BoundaryReport {
        f1: per_hand.and_then(|s| s.both.all().prf().2),
        gestures,
        kept_human,
        lifted: per_hand.map(|s| s.both.lifted),
        per_hand,
        placed: per_hand.map(|s| s.both.placed),
        wrote: dataset.boundaries_path(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_match_within_the_tolerance_once_each() {
        let t = match_events(&[10, 100, 130, 500], &[0, 112, 400]);
        // 10↔0 (10 frames), 100↔112 (12), 130 finds 112 taken, 500 is 100 from 400.
        assert_eq!(
            t,
            EventTally {
                matched: 2,
                detected: 4,
                truth: 3
            }
        );
        let (p, r, f) = t.prf();
        assert_eq!((p, r), (Some(0.5), Some(2.0 / 3.0)));
        assert!((f.unwrap() - 4.0 / 7.0).abs() < 1e-12);
    }
}
