//! `tipiano view`: one piece as a self-contained web page to watch.

use super::{CommandResult, parse_choice, print_json};
use crate::output::outln;
use clap::Args;
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::tables::fingering::Choice;
use std::path::PathBuf;

/// The piece and the motions a picture of it shows (`view`, `export gltf`).
#[derive(Args)]
pub struct Shown {
    /// The dataset.
    #[arg(long)]
    dataset: PathBuf,
    /// The piece to show.
    #[arg(long, value_parser = super::parse_piece)]
    piece: PieceId,
    /// The motion to show: captured, truth, synthesized (`synth --midi`), or a folder of
    /// <piece>.parquet files; give it twice to show two side by side.
    #[arg(long, default_value = "captured", num_args = 1, action = clap::ArgAction::Append,
          value_parser = super::parse_motion)]
    motion: Vec<MotionSource>,
}

impl Shown {
    /// The dataset opened, the piece's id checked, the motions named.
    pub fn open(
        &self,
    ) -> Result<(Dataset, PieceId, Vec<MotionSource>), Box<dyn std::error::Error>> {
        let dataset = Dataset::open(&self.dataset)?;
        Ok((dataset, self.piece.clone(), self.motion.clone()))
    }
}

#[derive(Args)]
pub struct ViewArgs {
    #[command(flatten)]
    shown: Shown,
    /// Which fingering lights the keys and numbers the fingers: best, human, rule, truth.
    #[arg(long, default_value = "best", value_parser = parse_choice)]
    fingering: Choice,
    /// The .html file to write.
    #[arg(long)]
    out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    force: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// The moments `metrics validity` lists for `source`'s motion of `piece` (none for a motion
/// without whole hands), to mark on the page's time bar.
fn flags(
    dataset: &Dataset,
    piece: &PieceId,
    source: &MotionSource,
) -> Result<Vec<scene::view::Flag>, Box<dyn std::error::Error>> {
    let Some(meta) = dataset
        .pieces(None)?
        .into_iter()
        .find(|p| p.piece_id == *piece)
    else {
        // The page says the piece is missing, naming the dataset's pieces.
        return Ok(Vec::new());
    };
    let networks = synth::stage4::default_bones(&onnx::ModelStore::chosen(None))?;
    let report = metrics::validity::report(
        &metrics::scorer::Scorer::open(dataset)?,
        &[meta],
        source,
        Some(networks),
        &metrics::validity::THRESHOLDS,
    )?;
    let mut flags: Vec<scene::view::Flag> = report.pieces[0]
        .validity
        .moments()
        .into_iter()
        .map(|(check, m)| {
            let (what, unit) = check.words();
            let value = match check {
                metrics::validity::Check::Limits => String::new(),
                _ => format!(" {:.1} {unit}", m.value),
            };
            scene::view::Flag {
                time_s: m.time_s,
                what: format!("{} {what}: {}{value}", m.hand, m.what),
            }
        })
        .collect();
    flags.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    Ok(flags)
}

pub fn run(args: ViewArgs) -> CommandResult {
    let _claim = super::claim_file(&args.out, args.force, "tipiano view")?;
    let (dataset, piece, sources) = args.shown.open()?;
    let flags = sources
        .iter()
        .map(|source| flags(&dataset, &piece, source))
        .collect::<Result<Vec<_>, _>>()?;
    let summary = scene::view::Pages::read(&dataset, args.fingering)?
        .write(&piece, &sources, &flags, &args.out)?;
    if args.json {
        return print_json(&summary);
    }
    outln!(
        "wrote {} ({:.1} MB): {}, {} frames, {} notes, {} moments `metrics validity` flags marked on the time bar; open it in a browser (FILE.html#t=12.5 opens at 12.5 s, &layout=overlay overlays two motions)",
        args.out.display(),
        summary.bytes as f64 / 1e6,
        summary.motions.join(" and "),
        summary.frames,
        summary.notes,
        summary.flags
    );
    if summary.out_of_range > 0 {
        outln!(
            "  warning: {} joint positions beyond ±{} m of the keyboard's origin shown as missing \
             (is the motion in millimetres? the dataset contract is metres)",
            summary.out_of_range,
            scene::FAR_M
        );
    }
    Ok(())
}
