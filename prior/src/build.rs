//! Building the prior from a dataset's training split.

use crate::{HandPrior, Prior, PriorExtras, PriorInfo, WristRegion, region_of};
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::keyboard::Keyboard;
use data_schema::parallel::map_pieces;
use data_schema::quantile::quantile;
use data_schema::tables::fingering::{self, Choice};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::notes::{self, Note};
use data_schema::tables::prior::{self, Basis, ENTRIES, PriorEntry};
use data_schema::tables::splits::Split;
use data_schema::{DataError, Finger, FingeringCode, Hand, Joint, Key, Missing};
use glam::Vec3;
use std::collections::HashMap;

/// How the prior is built.
#[derive(Clone, Copy, Debug)]
pub struct BuildOptions {
    /// Which fingering says which finger pressed a key.
    pub fingering: Choice,
    /// Entries with fewer frames are interpolated.
    pub min_count: u32,
    /// Read val and test pieces too (experiments only: the prior then knows the test set).
    pub allow_leakage: bool,
}

/// From the best fingering (reviewed, else the rule's), entries of fewer than 10 frames
/// interpolated, the training split only.
impl Default for BuildOptions {
    fn default() -> BuildOptions {
        BuildOptions {
            fingering: Choice::Best,
            min_count: 10,
            allow_leakage: false,
        }
    }
}

/// Heights binned for the hover median: 0.1 mm bins from −50 to +150 mm.
const HOVER_BINS: usize = 2000;
const HOVER_LOW: f32 = -0.050;
const HOVER_BIN: f32 = 0.0001;

/// What one piece contributes.
struct Sums {
    /// Pressing tip positions per entry index.
    samples: Vec<Vec<Vec3>>,
    hover: [Vec<u64>; 2],
    lateral: [[[(Vec3, u64); 5]; 5]; 2],
    wrist: [[(Vec3, u64); 8]; 2],
}

impl Sums {
    fn new() -> Sums {
        Sums {
            samples: vec![Vec::new(); ENTRIES],
            hover: [vec![0; HOVER_BINS], vec![0; HOVER_BINS]],
            lateral: [[[(Vec3::ZERO, 0); 5]; 5]; 2],
            wrist: [[(Vec3::ZERO, 0); 8]; 2],
        }
    }

    fn add(&mut self, other: Sums) {
        for (a, b) in self.samples.iter_mut().zip(other.samples) {
            a.extend(b);
        }
        for h in 0..2 {
            for (a, b) in self.hover[h].iter_mut().zip(&other.hover[h]) {
                *a += b;
            }
            for g in 0..5 {
                for f in 0..5 {
                    let (s, n) = other.lateral[h][g][f];
                    self.lateral[h][g][f].0 += s;
                    self.lateral[h][g][f].1 += n;
                }
            }
            for r in 0..8 {
                let (s, n) = other.wrist[h][r];
                self.wrist[h][r].0 += s;
                self.wrist[h][r].1 += n;
            }
        }
    }
}

/// The pieces the prior may read: the training split (all pieces with `allow_leakage`).
pub fn training_pieces(
    dataset: &Dataset,
    allow_leakage: bool,
) -> Result<Vec<PieceMeta>, DataError> {
    if allow_leakage {
        return dataset.pieces(None);
    }
    let path = dataset.splits_path();
    if !path.exists() {
        return Err(DataError::missing(
            &path,
            Missing::Splits,
            "no splits.csv: the prior reads the training split only",
        ));
    }
    dataset.pieces(Some(Split::Train))
}

/// A prior built and written into its dataset.
#[derive(Clone, Debug)]
pub struct Built {
    /// The prior.
    pub prior: Prior,
    /// Wall-clock seconds of building and writing it.
    pub seconds: f64,
}

/// Builds the prior of `pieces` ([`build`]) and writes it as the dataset's `prior.parquet` and
/// `prior.json`.
pub fn build_into(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &BuildOptions,
    tick: impl Fn() + Sync,
) -> Result<Built, DataError> {
    let started = std::time::Instant::now();
    let prior = build(dataset, pieces, options, tick)?;
    prior.write(&dataset.prior_path())?;
    Ok(Built {
        prior,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Builds the prior of `pieces` (see [`training_pieces`]).
pub fn build(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &BuildOptions,
    tick: impl Fn() + Sync,
) -> Result<Prior, DataError> {
    if pieces.is_empty() {
        return Err(DataError::invalid(
            dataset.splits_path(),
            "the training split has no pieces: a prior is learned from at least one",
        ));
    }
    let codes = fingering::required(dataset, options.fingering)?;
    let all_notes = notes::read(&dataset.notes_path())?;
    let mut by_piece: HashMap<&PieceId, Vec<(&Note, FingeringCode)>> = HashMap::new();
    for n in &all_notes {
        if let Some(code) = codes.get(&n.piece_id, n.note_id) {
            by_piece.entry(&n.piece_id).or_default().push((n, code));
        }
    }
    let fps = dataset.info().fps;
    let mut joints = vec![Joint::WRIST];
    joints.extend(Joint::fingertips());
    let per_piece = map_pieces(pieces, |piece| {
        let motion = dataset.read_motion(&MotionSource::Captured, piece, &joints)?;
        let n_frames = motion.n_frames();
        let mut sums = Sums::new();
        // Per hand and frame: the pressing (finger, key) pairs.
        let mut pressing: [Vec<Vec<(usize, Key)>>; 2] =
            [vec![Vec::new(); n_frames], vec![Vec::new(); n_frames]];
        for &(note, code) in by_piece
            .get(&piece.piece_id)
            .map(Vec::as_slice)
            .unwrap_or_default()
        {
            let Some((hand, finger)) = code.assignment() else {
                continue;
            };
            let at = |t: f64| (fps.frame_at_or_after(t) as usize).min(n_frames);
            for list in &mut pressing[hand.index()][at(note.onset_s)..at(note.offset_s)] {
                list.push((usize::from(finger.number()) - 1, note.key));
            }
        }
        let tip = |hand: Hand, frame: usize, f: usize| motion.frame(hand, frame)[1 + f];
        for hand in Hand::BOTH {
            let h = hand.index();
            for (frame, list) in pressing[h].iter().enumerate() {
                if list.is_empty() {
                    continue;
                }
                let mut down = [false; 5];
                let mut centroid = Vec3::ZERO;
                let mut key_sum = 0.0f32;
                for &(f, key) in list {
                    let p = tip(hand, frame, f);
                    sums.samples[prior::index(hand, Finger::ALL[f], key)].push(p);
                    down[f] = true;
                    centroid += p;
                    key_sum += key.index() as f32;
                }
                centroid /= list.len() as f32;
                let region = region_of(key_sum / list.len() as f32);
                let wrist = motion.frame(hand, frame)[0];
                sums.wrist[h][region].0 += wrist - centroid;
                sums.wrist[h][region].1 += 1;
                for f in (0..5).filter(|&f| !down[f]) {
                    let p = tip(hand, frame, f);
                    let bin = ((p.z - HOVER_LOW) / HOVER_BIN).floor();
                    sums.hover[h][(bin.max(0.0) as usize).min(HOVER_BINS - 1)] += 1;
                    for g in (0..5).filter(|&g| down[g]) {
                        sums.lateral[h][g][f].0 += p - tip(hand, frame, g);
                        sums.lateral[h][g][f].1 += 1;
                    }
                }
            }
        }
        tick();
        Ok::<_, DataError>(sums)
    })?;
    let mut sums = Sums::new();
    for s in per_piece {
        sums.add(s);
    }
    let measured: Vec<Option<PriorEntry>> = sums
        .samples
        .iter_mut()
        .enumerate()
        .map(|(i, samples)| {
            let (hand, finger, key) = unindex(i);
            (samples.len() as u32 >= options.min_count.max(1)).then(|| PriorEntry {
                hand,
                finger,
                key,
                n: samples.len() as u32,
                basis: Basis::Measured,
                stats: statistics(samples),
            })
        })
        .collect();
    let counts: Vec<u32> = sums.samples.iter().map(|s| s.len() as u32).collect();
    let entries = fill(&measured, &counts);
    let hands = [0, 1].map(|h| HandPrior {
        hover_z: median_of_bins(&sums.hover[h]),
        lateral: sums.lateral[h].map(|row| {
            row.map(|(s, n)| {
                if n > 0 {
                    (s / n as f32).to_array()
                } else {
                    [0.0; 3]
                }
            })
        }),
        wrist: sums.wrist[h].map(|(s, n)| WristRegion {
            n,
            offset: if n > 0 {
                (s / n as f32).to_array()
            } else {
                [0.0; 3]
            },
        }),
    });
    Ok(Prior {
        entries,
        extras: PriorExtras {
            info: PriorInfo {
                fingering: options.fingering.as_str().to_string(),
                min_count: options.min_count,
                pieces: pieces.iter().map(|p| p.piece_id.to_string()).collect(),
                leakage: options.allow_leakage,
            },
            hands,
            table: None,
        },
    })
}

fn unindex(i: usize) -> (Hand, Finger, Key) {
    let key = Key::new((i % Key::COUNT) as i64).expect("0..88");
    let hf = i / Key::COUNT;
    (Hand::BOTH[hf / 5], Finger::ALL[hf % 5], key)
}

/// Mean, sample standard deviation (n − 1, as pandas) and quartiles
/// ([`data_schema::quantile`], as numpy and pandas) per axis. Sorts `samples` per axis in passing.
fn statistics(samples: &mut [Vec3]) -> [Vec3; 5] {
    let n = samples.len();
    let mut out = [Vec3::ZERO; 5];
    let mut axis_values = vec![0.0f64; n];
    for a in 0..3 {
        for (v, s) in axis_values.iter_mut().zip(samples.iter()) {
            *v = f64::from(s[a]);
        }
        let mean = axis_values.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            axis_values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        axis_values.sort_by(f64::total_cmp);
        let quantile = |q: f64| quantile(&axis_values, q).expect("statistics of samples");
        let values = [
            mean,
            var.sqrt(),
            quantile(0.25),
            quantile(0.5),
            quantile(0.75),
        ];
        for (o, v) in out.iter_mut().zip(values) {
            o[a] = v as f32;
        }
    }
    out
}

/// Every entry: measured ones as they are; the others from the nearest measured keys of the
/// same colour and (hand, finger) on either side, shifted along Y by the difference of key
/// centres and weighted by closeness; failing that, the key's own geometry.
fn fill(measured: &[Option<PriorEntry>], counts: &[u32]) -> Vec<PriorEntry> {
    let keyboard = Keyboard::standard();
    let centre = |k: Key| keyboard.key(k).centre_y();
    // The typical spread, for entries with nothing to go on.
    let spreads: Vec<Vec3> = measured.iter().flatten().map(|e| e.std()).collect();
    let typical = if spreads.is_empty() {
        Vec3::splat(0.01)
    } else {
        spreads.iter().sum::<Vec3>() / spreads.len() as f32
    };
    (0..ENTRIES)
        .map(|i| {
            if let Some(e) = measured[i] {
                return e;
            }
            let (hand, finger, key) = unindex(i);
            let same_colour = |k: &Key| k.is_black() == key.is_black();
            let find = |keys: &mut dyn Iterator<Item = Key>| {
                keys.filter(same_colour)
                    .find_map(|k| measured[prior::index(hand, finger, k)].map(|e| (k, e)))
            };
            let below = find(&mut Key::all().rev().filter(|k| *k < key));
            let above = find(&mut Key::all().filter(|k| *k > key));
            let shifted = |(k, e): (Key, PriorEntry)| {
                let dy = centre(key) - centre(k);
                let mut stats = e.stats;
                for (s, stat) in stats.iter_mut().enumerate() {
                    if s != 1 {
                        stat.y += dy;
                    }
                }
                (k.index().abs_diff(key.index()) as f32, stats)
            };
            let stats = match (below.map(shifted), above.map(shifted)) {
                (Some((da, a)), Some((db, b))) => {
                    let wa = db / (da + db);
                    std::array::from_fn(|s| a[s] * wa + b[s] * (1.0 - wa))
                }
                (Some((_, a)), None) | (None, Some((_, a))) => a,
                (None, None) => {
                    let shape = keyboard.key(key);
                    let (min, max) = shape.outline.bounds();
                    let middle = Vec3::new(
                        (min.x + max.x) / 2.0,
                        shape.centre_y(),
                        shape.top_z - shape.travel / 2.0,
                    );
                    let basis = PriorEntry {
                        hand,
                        finger,
                        key,
                        n: counts[i],
                        basis: Basis::Geometric,
                        stats: [
                            middle,
                            typical,
                            middle - typical * 0.674,
                            middle,
                            middle + typical * 0.674,
                        ],
                    };
                    return basis;
                }
            };
            PriorEntry {
                hand,
                finger,
                key,
                n: counts[i],
                basis: Basis::Interpolated,
                stats,
            }
        })
        .collect()
}

/// The median of a binned distribution, at the bin's centre.
fn median_of_bins(bins: &[u64]) -> f32 {
    let total: u64 = bins.iter().sum();
    if total == 0 {
        return data_schema::units::mm_to_m(14.0);
    }
    let mut seen = 0;
    for (i, &c) in bins.iter().enumerate() {
        seen += c;
        if seen * 2 >= total {
            return HOVER_LOW + (i as f32 + 0.5) * HOVER_BIN;
        }
    }
    HOVER_LOW + HOVER_BINS as f32 * HOVER_BIN
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_match_numpy_and_pandas_conventions() {
        // x = 1, 2, 3, 4: mean 2.5, sample std 1.29099, quartiles 1.75 / 2.5 / 3.25.
        let mut s: Vec<Vec3> = [1.0, 2.0, 3.0, 4.0]
            .iter()
            .map(|&x| Vec3::new(x, 0.0, -x))
            .collect();
        let [mean, std, p25, p50, p75] = statistics(&mut s);
        assert_eq!((mean.x, p25.x, p50.x, p75.x), (2.5, 1.75, 2.5, 3.25));
        assert!((std.x - 1.290_994_4).abs() < 1e-6);
        assert_eq!((p25.z, p75.z), (-3.25, -1.75));
    }

    #[test]
    fn a_missing_entry_is_interpolated_from_same_colour_neighbours_shifted_along_y() {
        let keyboard = Keyboard::standard();
        let entry = |k: i64, y_off: f32| {
            let key = Key::new(k).unwrap();
            let y = keyboard.key(key).centre_y() + y_off;
            let p = Vec3::new(0.1, y, -0.005);
            PriorEntry {
                hand: Hand::Right,
                finger: Finger::Index,
                key,
                n: 50,
                basis: Basis::Measured,
                stats: [p, Vec3::splat(0.002), p, p, p],
            }
        };
        let mut measured = vec![None; ENTRIES];
        // C4 (39) and E4 (43), both white; D4 (41) missing between them; C#4 (40) black.
        measured[prior::index(Hand::Right, Finger::Index, Key::new(39).unwrap())] =
            Some(entry(39, 0.002));
        measured[prior::index(Hand::Right, Finger::Index, Key::new(43).unwrap())] =
            Some(entry(43, 0.004));
        let counts = vec![0; ENTRIES];
        let filled = fill(&measured, &counts);
        let d4 = filled[prior::index(Hand::Right, Finger::Index, Key::new(41).unwrap())];
        assert_eq!(d4.basis, Basis::Interpolated);
        let expected = keyboard.key(Key::new(41).unwrap()).centre_y() + 0.003;
        assert!(
            (d4.median().y - expected).abs() < 1e-6,
            "{} vs {expected}",
            d4.median().y
        );
        // A black key has no black neighbour measured: geometric, at the key's centre.
        let cs4 = filled[prior::index(Hand::Right, Finger::Index, Key::new(40).unwrap())];
        assert_eq!(cs4.basis, Basis::Geometric);
        assert!((cs4.median().y - keyboard.key(Key::new(40).unwrap()).centre_y()).abs() < 1e-6);
        assert!(filled.iter().all(|e| e.median().is_finite()));
    }
}
