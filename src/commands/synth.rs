//! `tipiano synth`: a stage of the synthesis cascade for a split's pieces, scored beside the
//! captured motion; `tipiano synth windows`: the networks' training material.

use super::{CommandResult, parse_choice, parse_split, pieces_bar, print_json};
use crate::output::{figure, outln};
use clap::{Args, Subcommand};
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::tables::fingering::Choice;
use data_schema::tables::metadata::{Difficulty, Period};
use data_schema::tables::splits::Split;
use fingering::method::Method;
use metrics::Prf;
use metrics::report::GroupFigures;
use onnx::ModelStore;
use std::path::{Path, PathBuf};
use synth::from_midi::{MidiFingering, MidiOptions};
use synth::guarantees::Masking;
use synth::inputs::FingeringFrom;
use synth::model::Backend;
use synth::score::PoseFigures;
use synth::training::{Target, WindowsOptions};
use synth::{Stage, SynthOptions, SynthReport};

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SynthArgs {
    #[command(subcommand)]
    command: Option<SynthCommand>,
    #[command(flatten)]
    run: Option<RunArgs>,
}

#[derive(Subcommand)]
enum SynthCommand {
    /// Write the training and validation windows the networks are trained on (`python -m
    /// train`): Stage-1 fingertips, press mask, fingering, MIDI context and target motion.
    Windows(WindowsArgs),
}

#[derive(Args)]
struct RunArgs {
    /// The dataset folder (with prior.parquet from `tipiano prior build`).
    #[arg(long, required_unless_present = "midi")]
    dataset: Option<PathBuf>,
    /// A MIDI file instead of a dataset: imported (hands from track names, or two unnamed
    /// tracks that keep to their registers, else assigned),
    /// fingered, synthesised, and written with its motion as a one-piece dataset in --out
    /// (motion in `synthesized/`: `--motion synthesized` for the other commands).
    #[arg(long, conflicts_with_all = ["dataset", "split", "no_masking", "allow_leakage", "embeddings"])]
    midi: Option<PathBuf>,
    /// The cascade stage to run: 1 (statistical fingertips), 2 (refined fingertips), 3 (and
    /// the wrist), 4 (whole hands: 21 joints). Default: 1 for a dataset, 4 for --midi.
    #[arg(long, value_parser = parse_stage)]
    stage: Option<Stage>,
    /// The pieces to synthesize.
    #[arg(long, default_value = "test", value_parser = parse_split)]
    split: Split,
    /// Which fingering drives the fingers. With --dataset: best, truth, rule, human (the
    /// dataset's tables), or a method on the notes alone, as for a MIDI file nobody fingered:
    /// auto (ArGNN and the planner combined), planner, argnn (the table then has its rows
    /// beside those of the annotated fingering, and --out its motion). With --midi: a method
    /// (auto, the default), a PIG file (.pig, .txt) or a CSV file (.csv: onset_s, pitch,
    /// finger 1–10), matched to the notes by pitch and onset. A method's fingering is made
    /// playable (a finger on two held keys, keys held beyond reach: re-fingered, counted).
    #[arg(long)]
    fingering: Option<String>,
    /// With --midi: the piece's musical period for the metadata (else Classical stands in,
    /// which dataset.json says; synthesis reads neither).
    #[arg(long, value_parser = super::corpus::parse_period, requires_all = ["midi", "difficulty"])]
    period: Option<Period>,
    /// With --midi: its Henle difficulty 1..=9 (else 5 stands in).
    #[arg(long, value_parser = super::import::parse_difficulty, requires_all = ["midi", "period"])]
    difficulty: Option<Difficulty>,
    /// Folder for <piece>.parquet files (motion layout, the stage's joints only): a new
    /// folder, or one synth wrote before (with --force); never a dataset's own `motion/`,
    /// `truth/` or `synthesized/`. With --midi, the dataset folder to create (new, or empty).
    #[arg(long)]
    out: PathBuf,
    /// Replace the motion of a folder an earlier `synth` wrote.
    #[arg(long, conflicts_with = "midi")]
    force: bool,
    /// Also write every earlier sub-stage's motion, a folder each under `stages/` of --out
    /// (`stages/stage-2.1`, …), for `metrics` and `view` to read (each is scored either way).
    #[arg(long, conflicts_with = "midi")]
    keep_stages: bool,
    /// The networks' folder (r1, r2, wrist, pose, pose_refine .onnx with their cards); when
    /// left out, the folder TIPIANO_MODELS names, else the models built into this program.
    #[arg(long)]
    models: Option<PathBuf>,
    /// Which ONNX implementation runs the networks: tract (built in) or onnxruntime (the
    /// library ORT_DYLIB_PATH names).
    #[arg(long, default_value = Backend::default().as_str(), value_parser = parse_backend)]
    backend: Backend,
    /// Do not hold a pressing fingertip's Y and Z at Stage 1's (the ablation).
    #[arg(long)]
    no_masking: bool,
    /// Score pieces the networks were trained on all the same.
    #[arg(long)]
    allow_leakage: bool,
    /// External per-frame embeddings of the MIDI (Parquet: piece_id, frame, e0 … e{D-1}),
    /// added to the networks' context after the 12 notes-built values: the networks must have been
    /// trained with the same kind (`synth windows --embeddings`).
    #[arg(long)]
    embeddings: Option<PathBuf>,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct WindowsArgs {
    /// The dataset folder (split, with a prior).
    #[arg(long)]
    dataset: PathBuf,
    /// The Parquet file to write.
    #[arg(long)]
    out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    force: bool,
    /// Which fingering drives Stage 1: best (reviewed, else the rule's: what a user has).
    #[arg(long, default_value = "best", value_parser = parse_choice)]
    fingering: Choice,
    /// What the networks learn: captured (what a user has) or truth (experiments only).
    #[arg(long, default_value = "captured", value_parser = parse_target)]
    target: Target,
    /// External per-frame embeddings of the MIDI (Parquet: piece_id, frame, e0 … e{D-1}),
    /// added to the networks' context after the 12 notes-built values.
    #[arg(long)]
    embeddings: Option<PathBuf>,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

/// `--stage N`: a stage this version has.
fn parse_stage(text: &str) -> Result<Stage, String> {
    let numbers: Vec<String> = Stage::ALL.iter().map(|s| s.number().to_string()).collect();
    text.parse()
        .ok()
        .and_then(Stage::from_number)
        .ok_or_else(|| format!("`{text}`: this version has stage {}", numbers.join(", ")))
}

pub fn parse_backend(text: &str) -> Result<Backend, String> {
    Backend::parse(text).ok_or_else(|| format!("`{text}` is not tract or onnxruntime"))
}

fn parse_target(text: &str) -> Result<Target, String> {
    match text {
        "captured" => Ok(Target::Captured),
        "truth" => Ok(Target::Truth),
        _ => Err(format!("`{text}` is not captured or truth")),
    }
}

pub fn run(args: SynthArgs) -> CommandResult {
    match (args.command, args.run) {
        (Some(SynthCommand::Windows(w)), _) => windows(w),
        (None, Some(run)) => synthesise(run),
        (None, None) => Err("give --dataset and --out (see `tipiano synth --help`)".into()),
    }
}

fn synthesise(args: RunArgs) -> CommandResult {
    let models = ModelStore::chosen(args.models.clone());
    let dataset = match (&args.dataset, &args.midi) {
        (_, Some(midi)) => return from_midi(midi, &args, models),
        (Some(dataset), None) => Dataset::open(dataset)?,
        (None, None) => return Err("give --dataset or --midi".into()),
    };
    let pieces = dataset.pieces(Some(args.split))?;
    let defaults = SynthOptions::writing_to(args.out);
    let fingering = match &args.fingering {
        Some(text) => parse_fingering_from(text)?,
        None => defaults.fingering,
    };
    let options = SynthOptions {
        stage: args.stage.unwrap_or(defaults.stage),
        fingering,
        force: args.force,
        keep_stages: args.keep_stages,
        models,
        backend: args.backend,
        masking: if args.no_masking {
            Masking::Off
        } else {
            Masking::On
        },
        allow_leakage: args.allow_leakage,
        embeddings: args.embeddings,
        ..defaults
    };
    // With a method on the notes the cascade runs twice: on the annotated fingering, then
    // the method's.
    let runs = match options.fingering {
        FingeringFrom::Notes(_) => 2,
        FingeringFrom::Dataset(_) => 1,
    };
    let bar = pieces_bar("synthesising", runs * pieces.len());
    let report = synth::run(&dataset, &pieces, &options, || bar.inc(1))?;
    bar.finish_and_clear();
    if args.json {
        return print_json(&report);
    }
    outln!(
        "wrote {} ({} pieces of the {} split)",
        report.out.display(),
        report.pieces,
        args.split
    );
    if !report.leaked.is_empty() {
        outln!(
            "warning: the networks were trained or validated on {} of these pieces (--allow-leakage): \
             their rows flatter them",
            report.leaked.len()
        );
    }
    print_report(&report, args.split);
    Ok(())
}

/// `synth --midi`: the one-piece dataset, its summary and its table.
fn from_midi(midi: &Path, args: &RunArgs, models: ModelStore) -> CommandResult {
    let fingering = match &args.fingering {
        Some(text) => MidiFingering::parse(text)?,
        None => MidiFingering::Notes(Method::Auto),
    };
    let options = MidiOptions {
        midi: midi.to_path_buf(),
        fingering,
        period: args.period.zip(args.difficulty),
        stage: args.stage.unwrap_or(Stage::Four),
        models,
        backend: args.backend,
        out: args.out.clone(),
    };
    let bar = pieces_bar("synthesising", 1);
    let report = synth::from_midi::run(&options, || bar.inc(1))?;
    bar.finish_and_clear();
    if args.json {
        return print_json(&report);
    }
    let i = &report.import;
    outln!(
        "wrote {} (piece {}): {} notes, {} pedal events",
        report.dataset.display(),
        report.piece,
        i.notes,
        i.pedal_events
    );
    super::import::print_skipped(&i.skipped);
    super::import::print_hands(&report.hands, Some(&report.hands_from));
    match &report.repair {
        Some(repair) => print_repair(&report.fingering, repair),
        None => {
            let p = report.playability;
            outln!(
                "  fingering {} (used as the file gives it): over its {} notes, {} pairs of keys \
                 held at once by one finger, {} pairs held beyond their fingers' reach",
                report.fingering,
                p.notes,
                p.finger_on_two_keys,
                p.beyond_reach
            );
        }
    }
    if report.metadata_stand_in {
        outln!(
            "  period and difficulty not given: {} / {} stand in (--period, --difficulty)",
            synth::from_midi::STAND_IN.0,
            synth::from_midi::STAND_IN.1
        );
    }
    outln!(
        "  motion: {} (as `--motion synthesized` for the other commands)",
        report.synth.out.display()
    );
    print_report(&report.synth, Split::Test);
    Ok(())
}

fn windows(args: WindowsArgs) -> CommandResult {
    let _claim = super::claim_file(&args.out, args.force, "tipiano synth windows")?;
    let dataset = Dataset::open(&args.dataset)?;
    let total = dataset.pieces(Some(Split::Train))?.len() + dataset.pieces(Some(Split::Val))?.len();
    let options = WindowsOptions {
        fingering: args.fingering,
        target: args.target,
        embeddings: args.embeddings,
        out: args.out,
    };
    let bar = pieces_bar("windows", total);
    let report = synth::training::write_windows(&dataset, &options, || bar.inc(1))?;
    bar.finish_and_clear();
    if args.json {
        return print_json(&report);
    }
    outln!(
        "wrote {}: {} training windows ({} pieces) and {} validation windows ({} pieces), \
         target {:?}, {} context values a frame, {} rows",
        report.out.display(),
        report.train_windows,
        report.train_pieces,
        report.val_windows,
        report.val_pieces,
        report.target,
        report.context_width,
        report.rows
    );
    Ok(())
}

/// `--fingering`: one of the dataset's choices, or a method on the notes.
fn parse_fingering_from(text: &str) -> Result<FingeringFrom, String> {
    if let Some(method) = Method::parse(text) {
        return Ok(FingeringFrom::Notes(method));
    }
    Choice::parse(text)
        .map(FingeringFrom::Dataset)
        .ok_or_else(|| {
            format!("`{text}` is not best, human, rule, truth, or a method: auto, planner, argnn")
        })
}

/// What making a method's fingering playable found and changed, as one line.
fn print_repair(method: &str, r: &fingering::repair::Repair) {
    let found = r.found.problems();
    let mut line = format!(
        "  fingering {method}: over its {} notes, {found} pairs of keys the hand could not play \
         as fingered ({} held by one finger, {} beyond their fingers' reach)",
        r.found.notes, r.found.finger_on_two_keys, r.found.beyond_reach
    );
    if found > 0 {
        line.push_str(&format!("; {} notes re-fingered", r.changed));
        let left = r.left.problems();
        if left > 0 {
            line.push_str(&format!(
                ", {left} pairs left as they were, the repair finding no playable fingering \
                 of them ({} held by one finger, {} beyond reach)",
                r.left.finger_on_two_keys, r.left.beyond_reach
            ));
        }
    }
    outln!("{line}");
}

/// The report as the paper's table: key contact and the figures against the reference, then
/// (where the reference is the truth) against the captured motion, then Stage 1's and the
/// last fingertip stage's error on pressing and free frames.
pub fn print_report(report: &SynthReport, split: Split) {
    outln!();
    let fingering = match report.fingering {
        FingeringFrom::Notes(method) => format!("best and {method}'s (rows marked ({method}))"),
        from => from.as_str().to_string(),
    };
    outln!(
        "{split} split, {} pieces, fingering {fingering}; frame-level key contact, Disklavier \
         thresholds (−1.19 / +10.38 mm)",
        report.pieces
    );
    if let (Some(judged), FingeringFrom::Notes(method)) = (report.notes_fingering, report.fingering)
    {
        if let Some(a) = judged.vs_truth {
            outln!(
                "fingering {method}: {:.1} % of {} notes as the truth",
                100.0 * a.rate().unwrap_or(0.0),
                a.notes
            );
        }
        print_repair(method.as_str(), &judged.repair);
    }
    let Some(reference) = &report.reference else {
        print_key_contact(report);
        return;
    };
    let against = format!("vs {reference}");
    outln!("{}", table_header(""));
    for r in &report.rows {
        outln!(
            "{:<16} {}  {}",
            r.method,
            prf(Some(r.f1)),
            figures(against.clone(), r.vs_reference.as_ref(), Choose::Both)
        );
        if let Some(captured) = &r.vs_captured {
            outln!(
                "{:<16} {}  {}",
                "",
                prf(None),
                figures(
                    format!("vs {}", MotionSource::Captured.label()),
                    Some(captured),
                    Choose::Both
                )
            );
        }
    }
    outln!();
    outln!("by hand, against the {reference}");
    outln!("{}", table_header("hand"));
    for r in &report.rows {
        let hands = [
            ("left", r.f1_left, Choose::Left),
            ("right", r.f1_right, Choose::Right),
        ];
        for (i, (hand, f1, choose)) in hands.into_iter().enumerate() {
            let method = if i == 0 { r.method.as_str() } else { "" };
            outln!(
                "{method:<16} {}  {}",
                prf(f1),
                figures(hand.into(), r.vs_reference.as_ref(), choose)
            );
        }
    }
    outln!();
    print_per_piece(report);
    outln!();
    for r in &report.rows {
        if let Some(sk) = r.vs_reference.and_then(|f| f.skeleton) {
            outln!(
                "{} skeleton: bone-length error {:.2} mm against the pianist's (left {:.2}, right \
                 {:.2}), {:.2} % of frames breaking a joint limit (left {:.2}, right {:.2}; the {}: \
                 {:.2} %)",
                r.method,
                sk.bone_error_mm.both,
                sk.bone_error_mm.left,
                sk.bone_error_mm.right,
                100.0 * sk.breaking_share.both,
                100.0 * sk.breaking_share.left,
                100.0 * sk.breaking_share.right,
                reference,
                100.0 * sk.reference_breaking_share.both
            );
        }
    }
    print_pose(report);
    for (label, split) in &report.press_split {
        outln!(
            "{label} fingertip error against the {}: {:.1} mm pressing ({:.0} % of fingertip-frames), \
             {:.1} mm free",
            reference,
            split.pressing_mm,
            100.0 * split.pressing_share,
            split.free_mm
        );
    }
}

/// The table where there is no motion to compare with (a MIDI file alone, fingering files):
/// key contact for both hands and each, and the per-piece test where there are pieces to test.
fn print_key_contact(report: &SynthReport) {
    outln!(
        "no reference motion: key contact only\n{:<16} {:>6} {:>6} {:>6}  {:>7} {:>8}",
        "method",
        "Prec",
        "Rec",
        "F1",
        "F1 left",
        "F1 right"
    );
    let f1 = |f: Option<Prf>| f.map_or("–".to_string(), |f| format!("{:.3}", f.f1));
    for r in &report.rows {
        outln!(
            "{:<16} {}  {:>7} {:>8}",
            r.method,
            prf(Some(r.f1)),
            f1(r.f1_left),
            f1(r.f1_right)
        );
    }
    if report.pieces > 1 {
        outln!();
        print_per_piece(report);
    }
    print_pose(report);
}

/// What Stage 4 did beside its motion, where it ran.
fn print_pose(report: &SynthReport) {
    if let Some(pose) = &report.pose {
        outln!(
            "Stage 4: the pianist's bones from the captured motion for {} pieces, the networks' \
             default hand for {}; Stage 4.3's smoothing moved the joints {:.2} mm on average",
            pose.bones_from_capture,
            pose.bones_default,
            pose.smoothing_change_mm
        );
        print_hand_kept(&pose.repairs);
    }
    if let Some(v) = &report.validity {
        print_validity_line(v);
    }
}

/// `metrics validity` of the motion written, in one line: the shares of frames beyond each
/// check, left / right.
fn print_validity_line(v: &metrics::validity::ValidityReport) {
    let [l, r] = &v.hands;
    let share = |n: usize, of: usize| 100.0 * n as f64 / of.max(1) as f64;
    // The counts beside the shares: a share of a few frames rounds to 0.00 %.
    let pair = |f: fn(&metrics::validity::Pooled) -> usize| {
        format!(
            "{:.2} / {:.2} % ({} / {})",
            share(f(l), l.frames),
            share(f(r), r.frames),
            f(l),
            f(r)
        )
    };
    outln!(
        "validity of the motion written (left / right): of the frames, a bone beyond ±{:.0} % \
         in {}, a joint faster than {} m/s in {}, a fingertip inside a key in {}, beyond the \
         joint limits in {}; the hands through each other in {} frames (`tipiano metrics \
         validity` lists the moments)",
        100.0 * v.thresholds.bone_share,
        pair(|h| h.bone_frames),
        v.thresholds.speed_m_s,
        pair(|h| h.speed_frames),
        pair(|h| h.key_frames),
        pair(|h| h.limit_frames),
        v.hands_through_frames
    );
    let stretched = l.reach_pairs + r.reach_pairs;
    if stretched > 0 {
        outln!(
            "  pairs of notes the fingering holds beyond their fingers' span: {} / {}; the \
             widest:",
            l.reach_pairs,
            r.reach_pairs
        );
        for (piece, m) in v.worst(metrics::validity::Check::Reach) {
            outln!(
                "  {piece} {:>9.3} s  frame {:>6}  {:<5} {}, {:.0} semitones beyond",
                m.time_s,
                m.frame,
                m.hand,
                m.what,
                m.value
            );
        }
    }
}

/// What Stage 4.4 repaired to keep the hands hands: totals, then the worst moments.
fn print_hand_kept(pieces: &[synth::PieceRepairs]) {
    let sum = |f: &dyn Fn(&synth::hand_kept::Repairs) -> usize| -> usize {
        pieces.iter().map(|p| f(&p.repairs)).sum()
    };
    let per_hand =
        |f: fn(&synth::hand_kept::HandRepairs) -> usize| sum(&|r| r.hands.iter().map(f).sum());
    let wrist = per_hand(|h| h.wrist_moved.frames);
    let tips = per_hand(|h| h.tips_pulled.frames);
    let pressing = per_hand(|h| h.pressing_tips_pulled);
    let bones = per_hand(|h| h.bones_fitted);
    let to_bones = per_hand(|h| h.tips_to_bones.frames);
    let slowed = per_hand(|h| h.slowed.frames);
    let bones_left = per_hand(|h| h.bones_left);
    let speed_left = per_hand(|h| h.speed_left);
    let limits_left = per_hand(|h| h.limits_left);
    let parted = sum(&|r| r.hands_parted.frames);
    let hands_left = sum(&|r| r.hands_left);
    outln!(
        "Stage 4.4 kept the hands hands: fingers fitted to their bones and joint limits in \
         {bones} hand-frames (a fingertip moved onto its fitted finger in {to_bones}); the hand moved towards a fingertip beyond reach \
         in {wrist}; a fingertip pulled back in {tips} ({pressing} of them pressing, which leave \
         their keys there); the hands pushed apart in {parted} frames; the hand moved ahead of \
         a leap faster than a hand in {slowed}. Left beyond the checks: {bones_left} \
         hand-frames with a bone beyond ±5 %, {speed_left} with a joint faster than 5 m/s, \
         {limits_left} beyond a joint limit, {hands_left} frames with the hands nearer than \
         10 mm (`tipiano metrics validity` names the joints)"
    );
    let mut worst: Vec<(&str, &metrics::validity::Moment, &str)> = Vec::new();
    for p in pieces {
        for h in &p.repairs.hands {
            worst.extend(
                h.tips_pulled
                    .worst
                    .iter()
                    .map(|m| (p.piece_id.as_str(), m, "pulled")),
            );
            worst.extend(
                h.tips_to_bones
                    .worst
                    .iter()
                    .map(|m| (p.piece_id.as_str(), m, "onto its finger")),
            );
            worst.extend(
                h.wrist_moved
                    .worst
                    .iter()
                    .map(|m| (p.piece_id.as_str(), m, "moved")),
            );
            worst.extend(
                h.slowed
                    .worst
                    .iter()
                    .map(|m| (p.piece_id.as_str(), m, "moved")),
            );
        }
    }
    worst.sort_by(|a, b| {
        (a.2 == "moved")
            .cmp(&(b.2 == "moved"))
            .then(b.1.value.total_cmp(&a.1.value))
    });
    if !worst.is_empty() {
        outln!("  largest repairs (fingertips moved first, then wrists and hands):");
    }
    for (piece, m, how) in worst.into_iter().take(metrics::validity::WORST) {
        outln!(
            "  {piece} {:>9.3} s  frame {:>6}  {:<5} {} {how} {:.1} mm",
            m.time_s,
            m.frame,
            m.hand,
            m.what,
            m.value
        );
    }
}

/// Which of a per-hand figure a table line shows.
#[derive(Clone, Copy)]
enum Choose {
    Left,
    Right,
    Both,
}

/// The table's column heads; `label` heads the column that says what a line is against.
fn table_header(label: &str) -> String {
    format!(
        "{:<16} {:>6} {:>6} {:>6}  {label:<22} {:>12} {:>9} {:>6} {:>8} {:>9} {:>8}",
        "method",
        "Prec",
        "Rec",
        "F1",
        "fingertip mm",
        "wrist mm",
        "MPJPE",
        "tip acc",
        "wrist acc",
        "full acc"
    )
}

/// Precision, recall and F1 as the table's first three columns (blank for `None`).
fn prf(value: Option<Prf>) -> String {
    match value {
        Some(p) => format!("{:>6.3} {:>6.3} {:>6.3}", p.precision, p.recall, p.f1),
        None => format!("{:>6} {:>6} {:>6}", "", "", ""),
    }
}

/// One line's position and acceleration figures, `label` before them (dashes for `None`).
fn figures(label: String, f: Option<&PoseFigures>, choose: Choose) -> String {
    let pick = |of: fn(&PoseFigures) -> &GroupFigures| {
        let v = of(f?);
        match choose {
            Choose::Left => v.left,
            Choose::Right => v.right,
            Choose::Both => v.both,
        }
    };
    format!(
        "{label:<22} {:>12} {:>9} {:>6} {:>8} {:>9} {:>8}",
        figure(pick(|f| &f.tip_mm), 1),
        figure(pick(|f| &f.wrist_mm), 1),
        figure(pick(|f| &f.mpjpe_mm), 1),
        figure(pick(|f| &f.tip_accel), 2),
        figure(pick(|f| &f.wrist_accel), 2),
        figure(pick(|f| &f.full_accel), 2)
    )
}

/// The rows piece by piece: mean ± sd and 95 % CI over the pieces, and each row's paired
/// t-test against the baseline (Stage 1).
fn print_per_piece(report: &SynthReport) {
    let against = report
        .rows
        .iter()
        .find_map(|r| r.vs_baseline.as_ref().map(|p| p.against.clone()));
    outln!(
        "per piece{} (mean ± sd, 95 % CI){}",
        report
            .reference
            .as_ref()
            .map(|r| format!(" against the {r}"))
            .unwrap_or_default(),
        against
            .as_ref()
            .map(|a| format!("; paired t-test of each row against {a}"))
            .unwrap_or_default()
    );
    outln!(
        "{:<16} {:<13} {:>17} {:>19} {:>11} {:>9}",
        "method",
        "figure",
        "mean ± sd",
        "95 % CI",
        "difference",
        "p"
    );
    for r in &report.rows {
        let tests = r.vs_baseline.as_ref().map(|p| p.tests.named());
        for (i, (name, summary)) in r.per_piece.named().into_iter().enumerate() {
            let Some(s) = summary else {
                continue;
            };
            let digits = if i == 0 { 3 } else { 1 };
            let test = tests.as_ref().and_then(|t| t[i].1);
            let (difference, p) = match test {
                Some(t) => (
                    format!("{:+.digits$}", t.mean_difference),
                    format_p(t.p_value),
                ),
                None => ("–".into(), "–".into()),
            };
            outln!(
                "{:<16} {:<13} {:>17} {:>19} {:>11} {:>9}",
                r.method,
                name,
                format!("{:.digits$} ± {:.digits$}", s.mean, s.sd),
                format!("{:.digits$} – {:.digits$}", s.ci_low, s.ci_high),
                difference,
                p
            );
        }
    }
}

/// A p-value as people read it: `< 0.001` below that, else three decimals.
fn format_p(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".into()
    } else {
        format!("{p:.3}")
    }
}
