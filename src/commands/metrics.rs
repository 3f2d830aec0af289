//! `tipiano metrics …`: key-contact F1, pose errors, threshold calibration, paired comparison.

use super::{CommandResult, parse_split, print_json};
use clap::{Args, Subcommand, ValueEnum};
use data_schema::dataset::Dataset;
use data_schema::tables::splits::Split;
use data_schema::units::m_to_mm;
use metrics::contact::Thresholds;
use metrics::evaluate::{self, F1Options, MotionSource, PieceF1};
use metrics::f1::{Level, Match};
use metrics::pose::Group;
use metrics::report::{self, F1Summary};
use metrics::stats::{paired_t_test, summarize};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum MetricsCommand {
    /// Key-contact precision / recall / F1 of a motion against the MIDI notes.
    ///
    /// A fingertip presses key k in a frame when it is over k's top surface (a ray cast down
    /// through the piano mesh) and lower than the threshold of k's colour. Ground truth: key k
    /// is down while a note of k sounds.
    F1(F1Args),
    /// MPJPE, fingertip and wrist error (mm) and acceleration ratios of a predicted motion
    /// against truth/ (or motion/ when the dataset has no truth, as the paper did).
    Pose {
        #[command(flatten)]
        common: Common,
        /// Folder of predicted <piece>.parquet files in the motion layout.
        #[arg(long)]
        motion: String,
    },
    /// Derive press thresholds from the annotated finger's tip height at note onsets.
    Calibrate {
        #[command(flatten)]
        common: Common,
        /// Motion to read heights from: captured, truth, or a folder.
        #[arg(long, default_value = "captured")]
        motion: String,
    },
    /// Paired t-test of per-piece F1 between two motions on the same pieces.
    Compare {
        /// First motion: captured, truth, or a folder of <piece>.parquet files.
        a: String,
        /// Second motion.
        b: String,
        #[command(flatten)]
        scoring: Scoring,
    },
}

#[derive(Args)]
pub struct Common {
    /// The dataset folder.
    #[arg(long)]
    dataset: PathBuf,
    /// Score only the pieces of this split (needs splits.csv).
    #[arg(long, value_parser = parse_split)]
    split: Option<Split>,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct Scoring {
    #[command(flatten)]
    common: Common,
    /// `disklavier` (−1.19 mm white, +10.38 mm black, from the white-key top plane) or
    /// `white=MM,black=MM`.
    #[arg(long, default_value = "disklavier", value_parser = Thresholds::parse)]
    thresholds: Thresholds,
    /// `key`: any finger counts (the paper's key-only); `key-finger`: the annotated finger must press.
    #[arg(long = "match", value_enum, default_value_t = MatchArg::Key)]
    matching: MatchArg,
    /// `frame`: TP/FP/FN summed over frames (silent frames with no detection add nothing; they
    /// are not free wins). `frame-mean`: per-frame scores averaged, as RoboPianist reports them
    /// (silent frames count as perfect). `note`: per note and per detected press.
    #[arg(long, value_enum, default_value_t = LevelArg::Frame)]
    level: LevelArg,
}

#[derive(Args)]
pub struct F1Args {
    #[command(flatten)]
    scoring: Scoring,
    /// Motion to score: captured, truth, or a folder of <piece>.parquet files.
    #[arg(long, default_value = "captured")]
    motion: String,
    /// Also write one row per piece to this CSV file.
    #[arg(long)]
    per_piece: Option<PathBuf>,
    /// Stratify by the pieces' difficulty or period (metadata.csv).
    #[arg(long, value_enum)]
    by: Option<ByArg>,
}

#[derive(Clone, Copy, ValueEnum)]
enum MatchArg {
    Key,
    KeyFinger,
}

#[derive(Clone, Copy, ValueEnum)]
enum LevelArg {
    Frame,
    FrameMean,
    Note,
}

#[derive(Clone, Copy, ValueEnum)]
enum ByArg {
    Difficulty,
    Period,
}

impl Scoring {
    fn options(&self) -> F1Options {
        F1Options {
            thresholds: self.thresholds,
            level: match self.level {
                LevelArg::Frame => Level::Frame,
                LevelArg::FrameMean => Level::FrameMean,
                LevelArg::Note => Level::Note,
            },
            matching: match self.matching {
                MatchArg::Key => Match::Key,
                MatchArg::KeyFinger => Match::KeyFinger,
            },
        }
    }
}

pub fn run(command: MetricsCommand) -> CommandResult {
    match command {
        MetricsCommand::F1(args) => f1(args),
        MetricsCommand::Pose { common, motion } => pose(common, motion),
        MetricsCommand::Calibrate { common, motion } => calibrate(common, motion),
        MetricsCommand::Compare { a, b, scoring } => compare(a, b, scoring),
    }
}

fn open(
    common: &Common,
) -> Result<(Dataset, Vec<data_schema::tables::metadata::PieceMeta>), Box<dyn std::error::Error>> {
    let dataset = Dataset::open(&common.dataset)?;
    let pieces = evaluate::select_pieces(&dataset, common.split)?;
    if pieces.is_empty() {
        return Err("no pieces to score (is the split empty?)".into());
    }
    Ok((dataset, pieces))
}

fn describe(options: &F1Options, pieces: usize, split: Option<Split>) -> String {
    let level = match options.level {
        Level::Frame => "frame level",
        Level::FrameMean => "frame-mean level",
        Level::Note => "note level",
    };
    let matching = match options.matching {
        Match::Key => "key matching",
        Match::KeyFinger => "key-and-finger matching",
    };
    let t = options.thresholds;
    let which = split.map_or("all".to_string(), |s| format!("the {s} split's"));
    format!(
        "{level}, {matching}, thresholds white {:+.2} mm / black {:+.2} mm; {which} {pieces} pieces",
        m_to_mm(t.white),
        m_to_mm(t.black)
    )
}

fn f1(args: F1Args) -> CommandResult {
    let common = &args.scoring.common;
    let (dataset, pieces) = open(common)?;
    let options = args.scoring.options();
    let source = MotionSource::parse(&args.motion);
    let scored = evaluate::f1(&dataset, &pieces, &source, options)?;
    if let Some(path) = &args.per_piece {
        report::write_per_piece_csv(path, &scored, options.level)?;
    }
    let all: Vec<&PieceF1> = scored.iter().collect();
    let summary = report::summarize_f1(&all, options.level);
    let strata: Option<Vec<(String, F1Summary)>> = args.by.map(|by| match by {
        ByArg::Difficulty => {
            report::stratify(&scored, options.level, |p| p.piece.difficulty.level())
                .into_iter()
                .map(|(k, s)| (format!("difficulty {k}"), s))
                .collect()
        }
        ByArg::Period => report::stratify(&scored, options.level, |p| p.piece.period)
            .into_iter()
            .map(|(k, s)| (k.to_string(), s))
            .collect(),
    });
    if common.json {
        let mut value = serde_json::json!({
            "motion": source.label(),
            "level": options.level,
            "match": options.matching,
            "thresholds_mm": { "white": m_to_mm(options.thresholds.white), "black": m_to_mm(options.thresholds.black) },
            "summary": summary,
        });
        if let Some(strata) = &strata {
            value["by"] = serde_json::to_value(
                strata
                    .iter()
                    .map(|(k, s)| serde_json::json!({ "group": k, "summary": s }))
                    .collect::<Vec<_>>(),
            )?;
        }
        return print_json(&value);
    }
    println!(
        "key contact: {}",
        describe(&options, summary.pieces, common.split)
    );
    println!(
        "{:<28} {:<6} {:>6} {:>6} {:>6}   {:>10} {:>10} {:>10}",
        "method", "hand", "Prec.", "Rec.", "F1", "TP", "FP", "FN"
    );
    print_rows(&source.label(), &summary);
    if let Some(s) = summary.per_piece_f1 {
        println!(
            "per-piece F1: mean {:.3} ± {:.3} (95% CI {:.3}–{:.3}, n = {})",
            s.mean, s.sd, s.ci_low, s.ci_high, s.n
        );
    }
    if let Some(strata) = strata {
        println!(
            "\n{:<16} {:>6} {:>6} {:>6} {:>6}   {:>18}",
            "group", "pieces", "Prec.", "Rec.", "F1", "per-piece F1"
        );
        for (name, s) in strata {
            let spread = s
                .per_piece_f1
                .map_or("–".into(), |p| format!("{:.3} ± {:.3}", p.mean, p.sd));
            println!(
                "{:<16} {:>6} {:>6.3} {:>6.3} {:>6.3}   {:>18}",
                name, s.pieces, s.both.prf.precision, s.both.prf.recall, s.both.prf.f1, spread
            );
        }
    }
    if let Some(path) = &args.per_piece {
        println!("per-piece scores written to {}", path.display());
    }
    Ok(())
}

fn print_rows(label: &str, s: &F1Summary) {
    for (i, (hand, h)) in [
        ("both", Some(&s.both)),
        ("left", s.left.as_ref()),
        ("right", s.right.as_ref()),
    ]
    .into_iter()
    .enumerate()
    {
        let name = if i == 0 { label } else { "" };
        let Some(h) = h else {
            println!(
                "{name:<28} {hand:<6} {:>6} {:>6} {:>6}   (some notes have no hand: see notes.parquet `hand`)",
                "–", "–", "–"
            );
            continue;
        };
        println!(
            "{:<28} {:<6} {:>6.3} {:>6.3} {:>6.3}   {:>10} {:>10} {:>10}",
            name,
            hand,
            h.prf.precision,
            h.prf.recall,
            h.prf.f1,
            h.tally.tp_detected,
            h.tally.fp,
            h.tally.fn_
        );
    }
}

fn pose(common: Common, motion: String) -> CommandResult {
    let (dataset, pieces) = open(&common)?;
    let pred = MotionSource::parse(&motion);
    let (reference, scored) = evaluate::pose(&dataset, &pieces, &pred)?;
    let pooled = report::pool_pose(&scored);
    if common.json {
        let mut value = serde_json::json!({ "motion": pred.label(), "reference": reference.label(), "pieces": scored.len() });
        for (g, group) in Group::ALL.iter().enumerate() {
            for (h, hand) in ["left", "right", "both"].iter().enumerate() {
                let sums = pooled[g][h];
                value[format!("{}_mm", group.key())][hand] =
                    sums.map_or(serde_json::Value::Null, |s| s.error_mm().into());
                value[format!("accel_ratio_{}", group.key())][hand] =
                    sums.map_or(serde_json::Value::Null, |s| s.accel_ratio().into());
            }
        }
        return print_json(&value);
    }
    println!(
        "pose of {} against {} over {} pieces (– : the prediction has no such joints)",
        pred.label(),
        reference.label(),
        scored.len()
    );
    println!(
        "{:<12} {:>8} {:>8} {:>8}   {:>8} {:>8} {:>8}",
        "", "error mm", "", "", "accel", "ratio", ""
    );
    println!(
        "{:<12} {:>8} {:>8} {:>8}   {:>8} {:>8} {:>8}",
        "group", "left", "right", "both", "left", "right", "both"
    );
    let cell =
        |v: Option<f64>, digits: usize| v.map_or("–".to_string(), |v| format!("{v:.digits$}"));
    for (g, group) in Group::ALL.iter().enumerate() {
        let name = match group {
            Group::Fingertips => "fingertip",
            Group::Wrist => "wrist",
            Group::Full => "full (MPJPE)",
        };
        let e: Vec<String> = (0..3)
            .map(|h| cell(pooled[g][h].map(|s| s.error_mm()), 1))
            .collect();
        let a: Vec<String> = (0..3)
            .map(|h| cell(pooled[g][h].map(|s| s.accel_ratio()), 2))
            .collect();
        println!(
            "{:<12} {:>8} {:>8} {:>8}   {:>8} {:>8} {:>8}",
            name, e[0], e[1], e[2], a[0], a[1], a[2]
        );
    }
    Ok(())
}

fn calibrate(common: Common, motion: String) -> CommandResult {
    let (dataset, pieces) = open(&common)?;
    let source = MotionSource::parse(&motion);
    let heights = evaluate::onset_heights(&dataset, &pieces, &source)?;
    let quantile = |v: &[f32], q: f64| -> Option<f32> {
        (!v.is_empty()).then(|| v[((v.len() - 1) as f64 * q).round() as usize])
    };
    let describe = |v: &[f32]| {
        let qs = [0.05, 0.25, 0.5, 0.75, 0.95].map(|q| quantile(v, q).map(m_to_mm));
        serde_json::json!({ "n": v.len(), "p05_mm": qs[0], "p25_mm": qs[1], "median_mm": qs[2], "p75_mm": qs[3], "p95_mm": qs[4] })
    };
    let (white, black) = (describe(&heights.white), describe(&heights.black));
    if common.json {
        return print_json(
            &serde_json::json!({ "motion": source.label(), "rule": "threshold = median tip height at onset", "white": white, "black": black }),
        );
    }
    println!(
        "tip height of the annotated finger at note onsets, {} ({} pieces)",
        source.label(),
        pieces.len()
    );
    println!(
        "{:<6} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "keys", "n", "p5", "p25", "median", "p75", "p95"
    );
    for (name, d) in [("white", &white), ("black", &black)] {
        let f = |k: &str| d[k].as_f64().map_or("–".into(), |v| format!("{v:+.2}"));
        println!(
            "{:<6} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8}",
            name,
            d["n"],
            f("p05_mm"),
            f("p25_mm"),
            f("median_mm"),
            f("p75_mm"),
            f("p95_mm")
        );
    }
    let m = |d: &serde_json::Value| {
        d["median_mm"]
            .as_f64()
            .map_or("–".into(), |v| format!("{v:.2}"))
    };
    println!(
        "thresholds (median at onset): --thresholds white={},black={}   (paper, FürElise: -1.19 / 10.38)",
        m(&white),
        m(&black)
    );
    Ok(())
}

fn compare(a: String, b: String, scoring: Scoring) -> CommandResult {
    let (dataset, pieces) = open(&scoring.common)?;
    let options = scoring.options();
    let (sa, sb) = (MotionSource::parse(&a), MotionSource::parse(&b));
    let f1_of = |s: &MotionSource| -> Result<Vec<f64>, Box<dyn std::error::Error>> {
        Ok(evaluate::f1(&dataset, &pieces, s, options)?
            .iter()
            .map(|p| p.tallies[0].prf(options.level).f1)
            .collect())
    };
    let (fa, fb) = (f1_of(&sa)?, f1_of(&sb)?);
    let test = paired_t_test(&fa, &fb);
    if scoring.common.json {
        return print_json(
            &serde_json::json!({ "a": sa.label(), "b": sb.label(), "a_f1": summarize(&fa), "b_f1": summarize(&fb), "paired_t_test": test }),
        );
    }
    println!(
        "per-piece F1 ({})",
        describe(&options, pieces.len(), scoring.common.split)
    );
    for (label, v) in [(sa.label(), &fa), (sb.label(), &fb)] {
        if let Some(s) = summarize(v) {
            println!(
                "  {:<28} {:.3} ± {:.3} (95% CI {:.3}–{:.3})",
                label, s.mean, s.sd, s.ci_low, s.ci_high
            );
        }
    }
    match test {
        Some(t) => println!(
            "paired t-test: mean difference {:+.4} (95% CI {:+.4} to {:+.4}), t({}) = {:.3}, p = {}",
            t.mean_difference,
            t.ci_low,
            t.ci_high,
            t.dof,
            t.t,
            format_p(t.p_value)
        ),
        None => {
            println!("paired t-test: not defined (fewer than two pieces, or identical differences)")
        }
    }
    Ok(())
}

/// p-values as journals print them: three decimals, or "< 0.001".
fn format_p(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".to_string()
    } else {
        format!("{p:.3}")
    }
}
