//! `tipiano import …`: real data into the dataset layout.

use super::corpus::parse_period;
use super::{CommandResult, pieces_bar, print_json};
use crate::output::outln;
use clap::Subcommand;
use data_schema::tables::metadata::{Difficulty, Period};
use import::{FureliseOptions, ImportMeta, ImportSummary, Input, PiecesMeta};
use std::path::{Path, PathBuf};

/// What every import asks for: where to write, and what the files do not say.
#[derive(clap::Args)]
pub struct ImportTarget {
    /// Folder to create (must not exist, or be empty); nothing is written there unless every
    /// file reads cleanly.
    #[arg(long)]
    out: PathBuf,
    /// Musical period recorded for every imported piece.
    #[arg(long, value_parser = parse_period, required_unless_present = "pieces_meta", requires = "difficulty")]
    period: Option<Period>,
    /// Henle difficulty level 1..=9 recorded for every imported piece.
    #[arg(long, value_parser = parse_difficulty, required_unless_present = "pieces_meta", requires = "period")]
    difficulty: Option<Difficulty>,
    /// Period and difficulty per piece instead: a CSV file with columns piece_id, period,
    /// difficulty, a row for every imported piece.
    #[arg(long, conflicts_with_all = ["period", "difficulty"])]
    pieces_meta: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
pub enum ImportCommand {
    /// MIDI performances: notes with the full tempo map, hands from track names (`Right Hand`,
    /// `RH`, `Links`, `MD`, …) or from two unnamed tracks that keep to their registers, the
    /// sustain pedal (CC64) as pedal.parquet, and a copy of each file.
    Midi {
        /// Standard MIDI files, one piece each.
        #[arg(required = true, num_args = 1..)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        target: ImportTarget,
    },
    /// A FürElise release folder (`metadata.json`, `dataset/000/motion.pkl` and `midi.mid`,
    /// `piano_meshes/`): captured joints, notes, pedal and the piano's meshes, read without
    /// Python, one piece at a time. Refuses motion whose fingertips do not reach the sounding
    /// keys (joints in another frame than the meshes).
    Furelise {
        /// The release folder (the one holding `dataset/`).
        src: PathBuf,
        /// Only these pieces, by the release's piece ids (`--pieces 0,5,12`).
        #[arg(long, value_delimiter = ',')]
        pieces: Vec<String>,
        /// Import motion that fails the plausibility check anyway.
        #[arg(long)]
        skip_plausibility: bool,
        #[command(flatten)]
        target: ImportTarget,
    },
    /// PIG fingering files (`//Version: PianoFingering_v170101`): notes and their expert
    /// fingering as `source = truth`; substitutions keep the later finger in `reason`.
    Pig {
        /// PIG files, one piece each.
        #[arg(required = true, num_args = 1..)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        target: ImportTarget,
    },
}

pub fn parse_difficulty(text: &str) -> Result<Difficulty, String> {
    text.parse::<u8>()
        .ok()
        .and_then(Difficulty::new)
        .ok_or_else(|| format!("`{text}`: expected a Henle level 1..=9"))
}

pub fn run(command: ImportCommand) -> CommandResult {
    let furelise;
    let (input, target) = match &command {
        ImportCommand::Midi { files, target } => (Input::Midi(files), target),
        ImportCommand::Furelise {
            src,
            pieces,
            skip_plausibility,
            target,
        } => {
            furelise = FureliseOptions {
                pieces: pieces.clone(),
                skip_plausibility: *skip_plausibility,
            };
            (Input::Furelise(src, &furelise), target)
        }
        ImportCommand::Pig { files, target } => (Input::Pig(files), target),
    };
    let meta = match (&target.pieces_meta, target.period, target.difficulty) {
        (Some(path), _, _) => ImportMeta::PerPiece(PiecesMeta::read(path)?),
        (None, Some(period), Some(difficulty)) => ImportMeta::Same { period, difficulty },
        _ => return Err("give --period and --difficulty, or --pieces-meta".into()),
    };
    let bar = pieces_bar("importing", 0);
    let summary = import::import(input, &target.out, &meta, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    if target.json {
        return print_json(&Imported {
            out: &target.out,
            summary,
        });
    }
    let format = input.format();
    outln!(
        "imported {} {} files into {}",
        summary.pieces,
        format.name(),
        target.out.display()
    );
    outln!("  notes          {}", summary.notes);
    if format.is_performance() {
        outln!("  pedal events   {}", summary.pedal_events);
        print_skipped(&summary.skipped);
    }
    if let Some(hands) = &summary.hands {
        print_hands(hands, None);
    }
    Ok(())
}

/// Where the notes' hands came from; with one file's `from`, which tracks and how well they
/// keep to their registers.
pub fn print_hands(counts: &import::midi::HandCounts, from: Option<&import::midi::HandsFrom>) {
    use import::midi::HandsFrom;
    let mut parts = Vec::new();
    if counts.track_names > 0 {
        parts.push(format!("{} from the tracks' names", counts.track_names));
    }
    if counts.register > 0 {
        parts.push(match from {
            Some(HandsFrom::Register(two)) => format!(
                "{} from the file's two unnamed tracks, which keep to their registers (track {} \
                 the left hand, track {} the right; {} of {} pairs of notes sounding together \
                 cross)",
                counts.register, two.lower_track, two.upper_track, two.crossed, two.together
            ),
            _ => format!(
                "{} from two unnamed tracks that keep to their registers",
                counts.register
            ),
        });
    }
    if counts.none > 0 {
        let why = match from {
            Some(HandsFrom::TwoTracksCrossing(two)) if two.together == 0 => {
                " (the file's two unnamed tracks never sound together: no sign of hands)".into()
            }
            Some(HandsFrom::TwoTracksCrossing(two)) => format!(
                " (the file's two unnamed tracks cross in {} of {} pairs of notes sounding \
                 together: voices, not hands)",
                two.crossed, two.together
            ),
            _ => String::new(),
        };
        parts.push(format!(
            "{} not given by the file, assigned note by note{why}",
            counts.none
        ));
    }
    if !parts.is_empty() {
        outln!("  hands: {}", parts.join(", "));
    }
}

/// What a MIDI import did not take as the file gave it, each reason by name, and nothing where
/// it took everything.
pub fn print_skipped(s: &import::midi::Skipped) {
    let doubled = format!(
        "doubled (the same key struck again within {:.0} ms, on another channel or track), \
         merged into the note they double",
        import::midi::DOUBLED_S * 1000.0
    );
    let reasons = [
        (s.outside_keyboard, "outside the 88 keys, left out"),
        (s.zero_length, "of zero length, left out"),
        (s.doubled, doubled.as_str()),
        (s.unreleased, "never released, ended at the file's end"),
    ];
    for (n, why) in reasons {
        if n > 0 {
            outln!("  {n} notes {why}");
        }
    }
    if s.trailing_bytes > 0 {
        outln!(
            "  {} bytes after the file's last track (padding), read past",
            s.trailing_bytes
        );
    }
}

/// `import … --json`: where the dataset went and what it holds.
#[derive(serde::Serialize)]
struct Imported<'a> {
    out: &'a Path,
    summary: ImportSummary,
}

#[derive(Subcommand)]
pub enum ExportCommand {
    /// One piece's notes and fingering as a PIG fingering file (sharps for black keys; offset
    /// velocity 80, which Tipiano does not keep).
    Pig {
        /// The dataset.
        #[arg(long)]
        dataset: PathBuf,
        /// The piece to export.
        #[arg(long, value_parser = super::parse_piece)]
        piece: data_schema::PieceId,
        /// The PIG file to write.
        #[arg(long)]
        out: PathBuf,
        /// Replace `--out` if it exists.
        #[arg(long)]
        force: bool,
    },
    /// One piece as a binary glTF file (.glb) for Blender, three.js and any glTF viewer: both
    /// hands' joints and bones animated at the motion's frame rate, the 88 keys going down and
    /// up with the notes; a second --motion stands beside the first with keys of its own.
    Gltf {
        #[command(flatten)]
        shown: super::view::Shown,
        /// The .glb file to write.
        #[arg(long)]
        out: PathBuf,
        /// Replace `--out` if it exists.
        #[arg(long)]
        force: bool,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn export(command: ExportCommand) -> CommandResult {
    let (dataset, piece, out, force) = match command {
        ExportCommand::Pig {
            dataset,
            piece,
            out,
            force,
        } => (dataset, piece, out, force),
        ExportCommand::Gltf {
            shown,
            out,
            force,
            json,
        } => return export_gltf(&shown, &out, force, json),
    };
    let _claim = super::claim_file(&out, force, "tipiano export pig")?;
    let dataset = data_schema::dataset::Dataset::open(&dataset)?;
    let n = import::export_pig(&dataset, &piece, &out)?;
    outln!("wrote {n} notes of {piece} to {}", out.display());
    Ok(())
}

fn export_gltf(shown: &super::view::Shown, out: &Path, force: bool, json: bool) -> CommandResult {
    let _claim = super::claim_file(out, force, "tipiano export gltf")?;
    let (dataset, piece, sources) = shown.open()?;
    let summary = scene::gltf::export(&dataset, &piece, &sources, out)?;
    if json {
        return print_json(&summary);
    }
    outln!(
        "wrote {} ({:.1} MB): {} over {:.1} s, {} joints animated, {} notes on the keys",
        out.display(),
        summary.bytes as f64 / 1e6,
        summary.motions.join(" beside "),
        summary.duration_s,
        summary.joints,
        summary.notes
    );
    if summary.far_positions > 0 {
        outln!(
            "  warning: {} joint positions beyond ±{} m of the keyboard's origin (is the motion in \
             millimetres? the dataset contract is metres)",
            summary.far_positions,
            scene::FAR_M
        );
    }
    if summary.bridged_joint_frames > 0 {
        outln!(
            "  {} joint-frames without a position held where the joint last was",
            summary.bridged_joint_frames
        );
    }
    Ok(())
}
