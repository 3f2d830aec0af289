//! Train / validation / test splits, stratified by difficulty (primary) and period
//! (secondary), deterministic for a seed.
//!
//! The design decision: systematic allocation. Pieces are ordered by difficulty, then period,
//! then a seeded hash of their id, and dealt out one by one to whichever split is furthest
//! behind its share so far. Every stretch of that order (one difficulty level, one period
//! within it) is then spread over the splits in proportion, which random sampling only does on
//! average. A last pass swaps pieces so that each split holds every difficulty level and
//! period present (when the split is large enough to), and reports what it could not cover.
#![deny(missing_docs)]

use data_schema::DataError;
use data_schema::PieceId;
use data_schema::dataset::Dataset;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::splits::{self, Split};
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

/// How the pieces are shared out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ratios {
    /// Exact counts (they must add up to the number of pieces).
    Counts([usize; 3]),
    /// Fractions (scaled to add up to 1).
    Fractions([f64; 3]),
}

/// As [`Ratios::parse`] reads it back.
impl std::fmt::Display for Ratios {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ratios::Counts([a, b, c]) => write!(f, "{a}/{b}/{c}"),
            Ratios::Fractions([a, b, c]) => write!(f, "{a}/{b}/{c}"),
        }
    }
}

impl Ratios {
    /// Parses `96/28/27` (counts, or proportions when they do not add up to the number of
    /// pieces) or `0.63/0.18/0.18` (fractions).
    pub fn parse(text: &str) -> Result<Ratios, String> {
        let parts: Vec<&str> = text.split('/').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(format!(
                "`{text}`: expected TRAIN/VAL/TEST, e.g. 96/28/27 or 0.63/0.18/0.18"
            ));
        }
        if let Ok(counts) = parts
            .iter()
            .map(|p| p.parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
        {
            if counts.iter().sum::<usize>() == 0 {
                return Err(format!("`{text}`: the parts add up to nothing"));
            }
            return Ok(Ratios::Counts([counts[0], counts[1], counts[2]]));
        }
        let f = parts
            .iter()
            .map(|p| p.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| format!("`{text}`: parts must be whole counts or fractions ≥ 0"))?;
        if f.iter().sum::<f64>() <= 0.0 {
            return Err(format!("`{text}`: the parts add up to nothing"));
        }
        Ok(Ratios::Fractions([f[0], f[1], f[2]]))
    }

    /// The number of units per split for `n` units: counts as given when they add up to
    /// `n`, else proportional, rounded by largest remainder (ties to the earlier split).
    pub fn targets(&self, n: usize) -> [usize; 3] {
        let weights = match *self {
            Ratios::Counts(c) if c.iter().sum::<usize>() == n => return c,
            Ratios::Counts(c) => c.map(|v| v as f64),
            Ratios::Fractions(f) => f,
        };
        let total: f64 = weights.iter().sum();
        let exact = weights.map(|w| w / total * n as f64);
        let mut counts = exact.map(|e| e.floor() as usize);
        let mut order = [0, 1, 2];
        order.sort_by(|&a, &b| {
            (exact[b] - exact[b].floor())
                .total_cmp(&(exact[a] - exact[a].floor()))
                .then(a.cmp(&b))
        });
        let mut left = n - counts.iter().sum::<usize>();
        for &i in order.iter().cycle() {
            if left == 0 {
                break;
            }
            counts[i] += 1;
            left -= 1;
        }
        counts
    }
}

/// Options of a split.
#[derive(Clone, Copy, Debug)]
pub struct SplitOptions {
    /// Shares.
    pub ratios: Ratios,
    /// Seed of the order within a stratum.
    pub seed: u64,
    /// Keep every pianist's pieces in one split.
    pub group_by_pianist: bool,
}

/// The paper's split: 96 / 28 / 27 of FürElise's 153 pieces (proportions on another count),
/// seed 0, pianists not kept together.
impl Default for SplitOptions {
    fn default() -> SplitOptions {
        SplitOptions {
            ratios: Ratios::Counts([96, 28, 27]),
            seed: 0,
            group_by_pianist: false,
        }
    }
}

/// A stratum value a split lacks.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Gap {
    /// The split.
    pub split: String,
    /// `difficulty 3` or `period Baroque`.
    pub stratum: String,
    /// Why it could not be covered.
    pub why: String,
}

/// The assignment and what it covers.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SplitResult {
    /// Every piece once, in `metadata.csv` order.
    #[serde(skip)]
    pub assignment: Vec<(PieceId, Split)>,
    /// Pieces per split.
    pub counts: [usize; 3],
    /// Split × difficulty level: pieces.
    pub by_difficulty: BTreeMap<u8, [usize; 3]>,
    /// Split × period: pieces.
    pub by_period: BTreeMap<String, [usize; 3]>,
    /// Strata a split lacks; empty when every split has every level and period.
    pub gaps: Vec<Gap>,
}

/// What a split of a dataset wrote.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SplitReport {
    /// The split.
    pub split: SplitResult,
    /// `splits.csv`.
    pub wrote: PathBuf,
}

/// Splits every piece of `dataset` and writes `splits.csv`, replacing any earlier one (the
/// caller decides whether that is wanted: models trained on the old split no longer match).
pub fn split_dataset(dataset: &Dataset, options: &SplitOptions) -> Result<SplitReport, DataError> {
    let pieces = dataset.pieces(None)?;
    let result = split(&pieces, options);
    let path = dataset.splits_path();
    splits::write(&path, &result.assignment)?;
    Ok(SplitReport {
        split: result,
        wrote: path,
    })
}

/// SplitMix64 of the seed and the piece id: a stable, seeded order within a stratum.
fn key(seed: u64, id: &str) -> u64 {
    let mut z = seed ^ 0x9e37_79b9_7f4a_7c15;
    for b in id.bytes() {
        z = (z ^ u64::from(b)).wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
    }
    z
}

/// Splits `pieces`.
pub fn split(pieces: &[PieceMeta], options: &SplitOptions) -> SplitResult {
    // Units: single pieces, or all pieces of a pianist.
    let mut units: Vec<Vec<usize>> = if options.group_by_pianist {
        let mut by: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for (i, p) in pieces.iter().enumerate() {
            by.entry(p.pianist_id.as_str()).or_default().push(i);
        }
        by.into_values().collect()
    } else {
        (0..pieces.len()).map(|i| vec![i]).collect()
    };
    let sort_key = |u: &Vec<usize>| {
        let difficulty = u
            .iter()
            .map(|&i| u32::from(pieces[i].difficulty.level()))
            .sum::<u32>()
            * 1000
            / u.len() as u32;
        let period = pieces[u[0]].period as u8;
        let name: String = u.iter().map(|&i| pieces[i].piece_id.as_str()).collect();
        (difficulty, period, key(options.seed, &name))
    };
    units.sort_by_cached_key(sort_key);
    let n = pieces.len();
    let targets = options.ratios.targets(n);
    let mut split_of = vec![Split::Train; n];
    let mut assigned = [0usize; 3];
    let mut dealt = 0usize;
    for unit in &units {
        dealt += unit.len();
        let deficit = |s: usize| targets[s] as f64 * dealt as f64 / n as f64 - assigned[s] as f64;
        let fits: Vec<usize> = (0..3)
            .filter(|&s| assigned[s] + unit.len() <= targets[s])
            .collect();
        let candidates = if fits.is_empty() { vec![0, 1, 2] } else { fits };
        let s = candidates
            .into_iter()
            .max_by(|&a, &b| deficit(a).total_cmp(&deficit(b)).then(b.cmp(&a)))
            .expect("three splits");
        for &i in unit {
            split_of[i] = Split::ALL[s];
        }
        assigned[s] += unit.len();
    }
    if !options.group_by_pianist {
        cover(pieces, &mut split_of);
    }
    summarize(pieces, split_of, options.group_by_pianist)
}

/// Swaps pieces so that each split gets every difficulty level and period present, taking a
/// piece from a split that keeps that value without it, and giving back one whose level and
/// period the receiving split holds twice.
fn cover(pieces: &[PieceMeta], split_of: &mut [Split]) {
    type Value = fn(&PieceMeta) -> u8;
    let values: [Value; 2] = [|p| p.difficulty.level(), |p| p.period as u8];
    for _round in 0..4 {
        let mut changed = false;
        for value in values {
            let present: BTreeSet<u8> = pieces.iter().map(value).collect();
            for s in Split::ALL {
                for &v in &present {
                    let count = |split: Split, f: &dyn Fn(&PieceMeta) -> bool| {
                        pieces
                            .iter()
                            .zip(split_of.iter())
                            .filter(|(p, x)| **x == split && f(p))
                            .count()
                    };
                    if count(s, &|p| value(p) == v) > 0 {
                        continue;
                    }
                    // A donor piece with value v from a split that has v at least twice.
                    let donor = (0..pieces.len()).find(|&i| {
                        split_of[i] != s
                            && value(&pieces[i]) == v
                            && count(split_of[i], &|p| value(p) == v) >= 2
                    });
                    // A piece of s whose level and period s holds at least twice.
                    let back = (0..pieces.len()).find(|&i| {
                        split_of[i] == s
                            && values
                                .iter()
                                .all(|f| count(s, &|p| f(p) == f(&pieces[i])) >= 2)
                    });
                    if let (Some(d), Some(b)) = (donor, back) {
                        split_of[b] = split_of[d];
                        split_of[d] = s;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
}

fn summarize(pieces: &[PieceMeta], split_of: Vec<Split>, grouped: bool) -> SplitResult {
    let index = |s: Split| Split::ALL.iter().position(|&x| x == s).expect("listed");
    let mut counts = [0; 3];
    let mut by_difficulty: BTreeMap<u8, [usize; 3]> = BTreeMap::new();
    let mut by_period: BTreeMap<String, [usize; 3]> = BTreeMap::new();
    for (p, &s) in pieces.iter().zip(&split_of) {
        counts[index(s)] += 1;
        by_difficulty.entry(p.difficulty.level()).or_default()[index(s)] += 1;
        by_period.entry(p.period.to_string()).or_default()[index(s)] += 1;
    }
    let mut gaps = Vec::new();
    let why = |total: usize, split: usize, kinds: usize| {
        if grouped {
            "pianists are kept whole, and none whose pieces include it went to this split"
                .to_string()
        } else if total < 3 {
            format!("only {total} piece(s) in the data have it")
        } else if split < kinds {
            format!("the split has {split} pieces for {kinds} values")
        } else {
            "no swap could add it without taking it from another split".to_string()
        }
    };
    let (levels, periods) = (by_difficulty.len(), by_period.len());
    for (stratum, table, kinds) in by_difficulty
        .iter()
        .map(|(l, c)| (format!("difficulty {l}"), c, levels))
        .chain(
            by_period
                .iter()
                .map(|(p, c)| (format!("period {p}"), c, periods)),
        )
    {
        for (i, s) in Split::ALL.iter().enumerate() {
            if table[i] == 0 {
                gaps.push(Gap {
                    split: s.to_string(),
                    stratum: stratum.clone(),
                    why: why(table.iter().sum(), counts[i], kinds),
                });
            }
        }
    }
    SplitResult {
        assignment: pieces
            .iter()
            .map(|p| p.piece_id.clone())
            .zip(split_of)
            .collect(),
        counts,
        by_difficulty,
        by_period,
        gaps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_round_by_largest_remainder() {
        assert_eq!(
            Ratios::parse("96/28/27").unwrap().targets(151),
            [96, 28, 27]
        );
        // 153 × (96, 28, 27) / 151 = 97.27, 28.37, 27.36.
        assert_eq!(
            Ratios::parse("96/28/27").unwrap().targets(153),
            [97, 29, 27]
        );
        assert_eq!(Ratios::parse("0.6/0.2/0.2").unwrap().targets(10), [6, 2, 2]);
        assert!(Ratios::parse("1/2").is_err());
        assert!(Ratios::parse("a/b/c").is_err());
        for nothing in ["0/0/0", "0.0/0/0"] {
            let err = Ratios::parse(nothing).unwrap_err();
            assert!(err.contains("add up to nothing"), "{nothing}: {err}");
        }
    }
}

#[cfg(test)]
mod corpus_sized {
    use super::*;
    use data_schema::tables::metadata::{Difficulty, Period};

    /// 153 pieces over levels 2..=9 and all seven periods, as the simulated corpus has them.
    fn pieces() -> Vec<PieceMeta> {
        (0..153)
            .map(|i| PieceMeta {
                piece_id: PieceId::new(&format!("p{i:03}")).unwrap(),
                title: "t".into(),
                composer: "c".into(),
                period: Period::ALL[(i * 3 + i / 21) % 7],
                difficulty: Difficulty::new(2 + (i % 8) as u8).unwrap(),
                pianist_id: format!("pianist-{:02}", i % 15),
                duration_s: 60.0,
                n_frames: 3597,
            })
            .collect()
    }

    fn options(seed: u64, group: bool) -> SplitOptions {
        SplitOptions {
            ratios: Ratios::parse("96/28/27").unwrap(),
            seed,
            group_by_pianist: group,
        }
    }

    #[test]
    fn the_default_covers_every_level_and_period_in_every_split() {
        let r = split(&pieces(), &options(0, false));
        assert_eq!(r.counts, [97, 29, 27]);
        assert!(r.gaps.is_empty(), "{:?}", r.gaps);
        // Difficulty is spread in proportion: no level has more than one piece off its share.
        for (level, c) in &r.by_difficulty {
            let total: usize = c.iter().sum();
            let share = total as f64 * 27.0 / 153.0;
            assert!((c[2] as f64 - share).abs() <= 1.5, "level {level}: {c:?}");
        }
        // Deterministic per seed; another seed gives another split of the same shape.
        assert_eq!(split(&pieces(), &options(0, false)), r);
        let other = split(&pieces(), &options(1, false));
        assert_ne!(other.assignment, r.assignment);
        assert_eq!(other.counts, r.counts);
    }

    #[test]
    fn grouping_by_pianist_keeps_each_pianist_in_one_split() {
        let all = pieces();
        let r = split(&all, &options(0, true));
        let mut of: BTreeMap<&str, BTreeSet<String>> = BTreeMap::new();
        for (p, (_, s)) in all.iter().zip(&r.assignment) {
            of.entry(p.pianist_id.as_str())
                .or_default()
                .insert(s.to_string());
        }
        assert!(of.values().all(|s| s.len() == 1), "{of:?}");
        assert_eq!(r.counts.iter().sum::<usize>(), 153);
        assert!(r.counts.iter().all(|&c| c > 0));
    }
}
