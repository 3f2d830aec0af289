//! `tipiano metrics …`: key-contact F1, pose errors, threshold calibration, paired comparison.

use super::{CommandResult, parse_split, print_json};
use crate::output::{figure, outln};
use clap::{Args, Subcommand, ValueEnum};
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::splits::Split;
use data_schema::units::m_to_mm;
use metrics::contact::Thresholds;
use metrics::pose::Group;
use metrics::report::{
    self, By, Calibration, Comparison, F1Report, F1Summary, PoseReport, Stratum,
};
use metrics::scorer::F1Options;
use metrics::{Level, Match};
use std::path::{Path, PathBuf};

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
        #[arg(long, value_parser = super::parse_motion)]
        motion: MotionSource,
        /// What to measure against: truth, captured, or a folder [default: truth where the
        /// dataset has it, else captured].
        #[arg(long, value_parser = super::parse_motion)]
        reference: Option<MotionSource>,
    },
    /// Whether a motion is a hand's, with nothing to compare it with: bone lengths against the
    /// hand's own, joint speed, fingertips inside keys, the hands through each other, joint
    /// limits; per hand, with the worst moments (piece, time, frame, joint).
    Validity {
        #[command(flatten)]
        common: Common,
        /// The motion: captured, truth, synthesized, or a folder of <piece>.parquet files.
        #[arg(long, default_value = "captured", value_parser = super::parse_motion)]
        motion: MotionSource,
        /// The models whose default hand a piece without a captured motion is judged against
        /// (that is the hand `synth` gave it): left out, the folder TIPIANO_MODELS names, else
        /// the models built into this program.
        #[arg(long)]
        models: Option<std::path::PathBuf>,
        /// Also draw one piece's checks over time, per hand, with their thresholds, into this
        /// SVG file (the piece: --piece, or the only one chosen).
        #[arg(long)]
        svg: Option<PathBuf>,
        /// The piece --svg draws.
        #[arg(long, requires = "svg")]
        piece: Option<String>,
        /// Replace the --svg file if it exists.
        #[arg(long, requires = "svg")]
        force: bool,
    },
    /// Derive press thresholds from the annotated finger's tip height at note onsets.
    Calibrate {
        #[command(flatten)]
        common: Common,
        /// Motion to read heights from: captured, truth, synthesized, or a folder.
        #[arg(long, default_value = "captured", value_parser = super::parse_motion)]
        motion: MotionSource,
    },
    /// Paired t-test of per-piece F1 between two motions on the same pieces.
    Compare {
        /// First motion: captured, truth, synthesized (`synth --midi`), or a folder of <piece>.parquet files.
        #[arg(value_parser = super::parse_motion)]
        a: MotionSource,
        /// Second motion.
        #[arg(value_parser = super::parse_motion)]
        b: MotionSource,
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
    /// Motion to score: captured, truth, synthesized (`synth --midi`), or a folder of <piece>.parquet files.
    #[arg(long, default_value = "captured", value_parser = super::parse_motion)]
    motion: MotionSource,
    /// Also write one row per piece to this CSV file.
    #[arg(long)]
    per_piece: Option<PathBuf>,
    /// Replace the `--per-piece` file if it exists.
    #[arg(long, requires = "per_piece")]
    force: bool,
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
        MetricsCommand::F1(args) => {
            let common = &args.scoring.common;
            let _claim = args
                .per_piece
                .as_ref()
                .map(|path| super::claim_file(path, args.force, "tipiano metrics f1"))
                .transpose()?;
            let (dataset, pieces) = open(common)?;
            let options = args.scoring.options();
            let by = args.by.map(|by| match by {
                ByArg::Difficulty => By::Difficulty,
                ByArg::Period => By::Period,
            });
            let source = args.motion.clone();
            let scorer = metrics::scorer::Scorer::open(&dataset)?;
            let result = report::f1_report(&scorer, &pieces, &source, options, by)?;
            if let Some(path) = &args.per_piece {
                report::write_per_piece_csv(path, &result.pieces, options.level)?;
            }
            if common.json {
                return print_json(&result);
            }
            print_f1(&result, options, common.split, args.per_piece.as_deref());
            super::say_piano(dataset.root(), result.piano);
            Ok(())
        }
        MetricsCommand::Pose {
            common,
            motion,
            reference,
        } => {
            let (dataset, pieces) = open(&common)?;
            let asked = reference.is_some();
            let reference = reference.unwrap_or_else(|| dataset.reference_motion());
            if !asked
                && let Some(piece) = pieces
                    .iter()
                    .find(|p| !reference.path(&dataset, &p.piece_id).exists())
            {
                return Err(format!(
                    "{}: piece {} has neither a true nor a captured motion to compare with (a \
                     dataset `synth --midi` made has none): `tipiano metrics validity --dataset \
                     {} --motion {}` judges a motion with no reference, or name one with \
                     --reference",
                    dataset.root().display(),
                    piece.piece_id,
                    dataset.root().display(),
                    motion.text()
                )
                .into());
            }
            let result = report::pose_report(&dataset, &pieces, &motion, &reference)?;
            if common.json {
                return print_json(&result);
            }
            print_pose(&result);
            Ok(())
        }
        MetricsCommand::Validity {
            common,
            motion,
            models,
            svg,
            piece,
            force,
        } => {
            let (dataset, pieces) = open(&common)?;
            let drawn = svg
                .map(|svg| -> Result<_, Box<dyn std::error::Error>> {
                    let claim = super::claim_file(&svg, force, "tipiano metrics validity")?;
                    Ok((svg, claim, drawn_piece(&pieces, piece.as_deref())?))
                })
                .transpose()?;
            let networks = synth::stage4::default_bones(&onnx::ModelStore::chosen(models))?;
            let source = motion;
            let limits = &metrics::validity::THRESHOLDS;
            let scorer = metrics::scorer::Scorer::open(&dataset)?;
            let result =
                metrics::validity::report(&scorer, &pieces, &source, Some(networks), limits)?;
            if let Some((svg, _claim, piece)) = &drawn {
                let series = metrics::validity::piece_series(
                    &dataset,
                    piece,
                    &source,
                    Some(networks),
                    limits,
                )?;
                let text = metrics::validity_svg::render(
                    &series,
                    piece.piece_id.as_str(),
                    &source.label(),
                    limits,
                    dataset.info().fps,
                );
                data_schema::durable::atomic::write_bytes_atomic(svg, text.as_bytes())?;
            }
            if common.json {
                return print_json(&result);
            }
            print_validity(&result);
            if let Some((svg, _, piece)) = &drawn {
                outln!("drawn: {} (piece {})", svg.display(), piece.piece_id);
            }
            Ok(())
        }
        MetricsCommand::Calibrate { common, motion } => {
            let (dataset, pieces) = open(&common)?;
            let scorer = metrics::scorer::Scorer::open(&dataset)?;
            let result = report::calibrate(&scorer, &pieces, &motion)?;
            if common.json {
                return print_json(&result);
            }
            print_calibration(&result, pieces.len());
            Ok(())
        }
        MetricsCommand::Compare { a, b, scoring } => {
            let (dataset, pieces) = open(&scoring.common)?;
            let options = scoring.options();
            let scorer = metrics::scorer::Scorer::open(&dataset)?;
            let result = report::compare(&scorer, &pieces, &a, &b, options)?;
            if scoring.common.json {
                return print_json(&result);
            }
            outln!(
                "per-piece F1 ({})",
                describe(&options, pieces.len(), scoring.common.split)
            );
            print_comparison(&result);
            Ok(())
        }
    }
}

/// The piece `metrics validity --svg` draws: the one `--piece` names among those chosen, or
/// the only one chosen.
fn drawn_piece(pieces: &[PieceMeta], named: Option<&str>) -> Result<PieceMeta, String> {
    match named {
        Some(name) => pieces
            .iter()
            .find(|p| p.piece_id.as_str() == name)
            .cloned()
            .ok_or_else(|| {
                format!(
                    "--piece {name}: no such piece among the {} chosen",
                    pieces.len()
                )
            }),
        None if pieces.len() == 1 => Ok(pieces[0].clone()),
        None => Err(format!(
            "--svg draws one piece: name it with --piece (of the {} chosen, the first is {})",
            pieces.len(),
            pieces[0].piece_id
        )),
    }
}

fn open(common: &Common) -> Result<(Dataset, Vec<PieceMeta>), Box<dyn std::error::Error>> {
    let dataset = Dataset::open(&common.dataset)?;
    let pieces = dataset.pieces(common.split)?;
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

fn print_f1(result: &F1Report, options: F1Options, split: Option<Split>, per_piece: Option<&Path>) {
    let summary = &result.summary;
    outln!("key contact: {}", describe(&options, summary.pieces, split));
    outln!(
        "{:<28} {:<6} {:>6} {:>6} {:>6}   {:>10} {:>10} {:>10}",
        "method",
        "hand",
        "Prec.",
        "Rec.",
        "F1",
        "TP",
        "FP",
        "FN"
    );
    print_rows(&result.motion, summary);
    if let Some(s) = summary.per_piece_f1 {
        outln!(
            "per-piece F1: mean {:.3} ± {:.3} (95% CI {:.3}–{:.3}, n = {})",
            s.mean,
            s.sd,
            s.ci_low,
            s.ci_high,
            s.n
        );
    }
    if let Some(strata) = &result.by {
        outln!(
            "\n{:<16} {:>6} {:>6} {:>6} {:>6}   {:>18}",
            "group",
            "pieces",
            "Prec.",
            "Rec.",
            "F1",
            "per-piece F1"
        );
        for Stratum { group, summary: s } in strata {
            let spread = s
                .per_piece_f1
                .map_or("–".into(), |p| format!("{:.3} ± {:.3}", p.mean, p.sd));
            outln!(
                "{:<16} {:>6} {:>6.3} {:>6.3} {:>6.3}   {:>18}",
                group,
                s.pieces,
                s.both.prf.precision,
                s.both.prf.recall,
                s.both.prf.f1,
                spread
            );
        }
    }
    if let Some(path) = per_piece {
        outln!("per-piece scores written to {}", path.display());
    }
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
            outln!(
                "{name:<28} {hand:<6} {:>6} {:>6} {:>6}   (some notes have no hand: see notes.parquet `hand`)",
                "–",
                "–",
                "–"
            );
            continue;
        };
        let [p, r, f] = h.defined().map(|v| figure(v, 3));
        outln!(
            "{:<28} {:<6} {:>6} {:>6} {:>6}   {:>10} {:>10} {:>10}",
            name,
            hand,
            p,
            r,
            f,
            h.tally.tp_detected,
            h.tally.fp,
            h.tally.fn_
        );
    }
}

fn print_validity(result: &metrics::validity::ValidityReport) {
    use metrics::validity::Check;
    let t = &result.thresholds;
    outln!(
        "validity of {} over {} pieces, with nothing to compare it with",
        result.motion,
        result.pieces.len()
    );
    let [l, r] = &result.hands;
    let row = |name: &str, left: String, right: String| {
        outln!("{name:<44} {left:>18} {right:>18}");
    };
    // The count beside the share: a share of a few frames rounds to 0.00 %.
    let share = |n: usize, of: usize| {
        if of == 0 {
            "–".to_string()
        } else {
            format!("{:.2} % ({n})", 100.0 * n as f64 / of as f64)
        }
    };
    let shares = |name: &str, f: fn(&metrics::validity::Pooled) -> usize| {
        row(name, share(f(l), l.frames), share(f(r), r.frames));
    };
    let whole = |h: &metrics::validity::Pooled, v: f64| {
        if h.whole_frames == 0 {
            "–".to_string()
        } else {
            format!("{v:.1}")
        }
    };
    // Bones and joint limits of whole hands only.
    let whole_shares = |name: &str, f: fn(&metrics::validity::Pooled) -> usize| {
        row(
            name,
            share(f(l), l.whole_frames),
            share(f(r), r.whole_frames),
        );
    };
    row("", "left".into(), "right".into());
    row("frames", l.frames.to_string(), r.frames.to_string());
    row(
        "bones: the capture's / the networks' (pieces)",
        format!("{} / {}", l.bones_from_capture, l.bones_from_networks),
        format!("{} / {}", r.bones_from_capture, r.bones_from_networks),
    );
    row(
        "longest stretch of a bone, %",
        whole(l, l.stretch_max_pct),
        whole(r, r.stretch_max_pct),
    );
    row(
        "largest squeeze of a bone, %",
        whole(l, l.squeeze_max_pct),
        whole(r, r.squeeze_max_pct),
    );
    let bone_label = format!("frames with a bone beyond ±{:.0} %", 100.0 * t.bone_share);
    whole_shares(&bone_label, |h| h.bone_frames);
    row(
        "fastest joint, m/s",
        format!("{:.2}", l.fastest_m_s),
        format!("{:.2}", r.fastest_m_s),
    );
    let speed_label = format!("frames with a joint faster than {} m/s", t.speed_m_s);
    shares(&speed_label, |h| h.speed_frames);
    let key_label = format!(
        "frames with a fingertip {:.0} mm inside a key",
        1000.0 * t.key_depth_m
    );
    shares(&key_label, |h| h.key_frames);
    whole_shares("frames beyond the joint limits", |h| h.limit_frames);
    row(
        "note pairs held beyond their fingers' span",
        l.reach_pairs.to_string(),
        r.reach_pairs.to_string(),
    );
    outln!(
        "hands through each other (joints closer than {:.0} mm): {} frames; the closest {}",
        1000.0 * t.hands_apart_m,
        result.hands_through_frames,
        result
            .closest_mm
            .map_or("–".to_string(), |c| format!("{c:.1} mm"))
    );
    if l.partial_pieces + r.partial_pieces > 0 {
        outln!(
            "hands with fewer than 21 joints (left / right: {} / {} pieces): speed and keys \
             checked, bones, limits and the hands through each other not",
            l.partial_pieces,
            r.partial_pieces
        );
    }
    if !result.incomplete.is_empty() {
        outln!(
            "not checked (a hand with no joints or no frames): {}",
            result.incomplete.join(", ")
        );
    }
    for check in [
        Check::Bone,
        Check::Speed,
        Check::Key,
        Check::Hands,
        Check::Limits,
        Check::Reach,
    ] {
        let (what, unit) = check.words();
        let worst = result.worst(check);
        if worst.is_empty() {
            continue;
        }
        outln!("worst moments, {what}:");
        for (piece, m) in worst {
            let value = match check {
                Check::Limits => String::new(),
                Check::Reach => format!(" {:.0} {unit}", m.value),
                _ => format!(" {:.2} {unit}", m.value),
            };
            outln!(
                "  {piece} {:>9.3} s  frame {:>6}  {:<5} {}{value}",
                m.time_s,
                m.frame,
                m.hand,
                m.what
            );
        }
    }
}

fn print_pose(result: &PoseReport) {
    outln!(
        "pose of {} against {} over {} pieces (– : the prediction has no such joints)",
        result.motion,
        result.reference,
        result.pieces
    );
    outln!(
        "{:<12} {:>8} {:>8} {:>8}   {:>8} {:>8} {:>8}",
        "",
        "error mm",
        "",
        "",
        "accel",
        "ratio",
        ""
    );
    outln!(
        "{:<12} {:>8} {:>8} {:>8}   {:>8} {:>8} {:>8}",
        "group",
        "left",
        "right",
        "both",
        "left",
        "right",
        "both"
    );
    for group in Group::ALL {
        let name = match group {
            Group::Fingertips => "fingertip",
            Group::Wrist => "wrist",
            Group::Full => "full (MPJPE)",
        };
        let (e, a) = (result.error_mm(group), result.accel_ratio(group));
        outln!(
            "{:<12} {:>8} {:>8} {:>8}   {:>8} {:>8} {:>8}",
            name,
            figure(e.left, 1),
            figure(e.right, 1),
            figure(e.both, 1),
            figure(a.left, 2),
            figure(a.right, 2),
            figure(a.both, 2)
        );
    }
    let Some(sk) = &result.skeleton else {
        return;
    };
    if sk.pianists_bones == sk.pieces {
        outln!(
            "skeleton, against the pianist's bones (medians of the captured motion) and the limits the performer obeys:"
        );
    } else {
        outln!(
            "skeleton, against the bones of the reference itself (its medians: {} of {} pieces \
             have no capture, so no pianist's bones to compare with) and the limits the \
             performer obeys:",
            sk.pieces - sk.pianists_bones,
            sk.pieces
        );
    }
    outln!(
        "{:<34} {:>8} {:>8} {:>8}   {:>9}",
        "",
        "left",
        "right",
        "both",
        "reference"
    );
    let pct = |v: f64| format!("{:.2} %", 100.0 * v);
    let row = |name: &str, v: &data_schema::PerHand<f64>, r: f64, f: &dyn Fn(f64) -> String| {
        outln!(
            "{:<34} {:>8} {:>8} {:>8}   {:>9}",
            name,
            f(v.left),
            f(v.right),
            f(v.both),
            f(r)
        );
    };
    let mm = |v: f64| format!("{v:.2}");
    row(
        "bone-length error, mm",
        &sk.bone_error_mm,
        sk.reference_bone_error_mm.both,
        &mm,
    );
    row(
        "frames breaking a joint limit",
        &sk.breaking_share,
        sk.reference_breaking_share.both,
        &pct,
    );
    let [m, r] = &sk.by_limit;
    outln!(
        "  of them bending backwards {} (reference {}), flexed beyond range {} (reference {})",
        pct(m.backwards),
        pct(r.backwards),
        pct(m.overflexed),
        pct(r.overflexed)
    );
    outln!(
        "MCP abduction beyond the clinical {:.0}° (not a performer limit): {} (reference {})",
        sk.limits.mcp_abduction_deg,
        pct(m.abducted),
        pct(r.abducted)
    );
}

fn print_calibration(result: &Calibration, pieces: usize) {
    outln!(
        "tip height of the annotated finger at note onsets, {} ({pieces} pieces)",
        result.motion
    );
    outln!(
        "{:<6} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "keys",
        "n",
        "p5",
        "p25",
        "median",
        "p75",
        "p95"
    );
    let f = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:+.2}"));
    for (name, q) in [("white", &result.white), ("black", &result.black)] {
        outln!(
            "{:<6} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8}",
            name,
            q.n,
            f(q.p05_mm),
            f(q.p25_mm),
            f(q.median_mm),
            f(q.p75_mm),
            f(q.p95_mm)
        );
    }
    let m = |v: Option<f64>| figure(v, 2);
    outln!(
        "thresholds (median at onset): --thresholds white={},black={}   (paper, FürElise: -1.19 / 10.38)",
        m(result.white.median_mm),
        m(result.black.median_mm)
    );
}

fn print_comparison(result: &Comparison) {
    for (label, summary) in [(&result.a, result.a_f1), (&result.b, result.b_f1)] {
        if let Some(s) = summary {
            outln!(
                "  {:<28} {:.3} ± {:.3} (95% CI {:.3}–{:.3})",
                label,
                s.mean,
                s.sd,
                s.ci_low,
                s.ci_high
            );
        }
    }
    match result.paired_t_test {
        Some(t) => outln!(
            "paired t-test: mean difference {:+.4} (95% CI {:+.4} to {:+.4}), t({}) = {:.3}, p = {}",
            t.mean_difference,
            t.ci_low,
            t.ci_high,
            t.dof,
            t.t,
            format_p(t.p_value)
        ),
        None => {
            outln!("paired t-test: not defined (fewer than two pieces, or identical differences)")
        }
    }
}

/// p-values as journals print them: three decimals, or "< 0.001".
fn format_p(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".to_string()
    } else {
        format!("{p:.3}")
    }
}
