//! `tipiano view`: one piece as a self-contained web page to watch.

use super::{CommandResult, parse_choice, print_json};
use crate::output::outln;
use clap::Args;
use data_schema::dataset::{Dataset, MotionSource, PieceId};
use data_schema::tables::fingering::Choice;
use std::path::PathBuf;

/// The piece and the motions a picture of it shows (`view`, `export gltf`).
#[derive(Args)]
pub struct Shown {
    /// The dataset.
    #[arg(long)]
    dataset: PathBuf,
    /// The piece to show.
    #[arg(long)]
    piece: String,
    /// The motion to show: captured, truth, synthesized (`synth --midi`), or a folder of
    /// <piece>.parquet files; give it twice to show two side by side.
    #[arg(long, default_value = "captured", num_args = 1, action = clap::ArgAction::Append)]
    motion: Vec<String>,
}

impl Shown {
    /// The dataset opened, the piece's id checked, the motions named.
    pub fn open(
        &self,
    ) -> Result<(Dataset, PieceId, Vec<MotionSource>), Box<dyn std::error::Error>> {
        let dataset = Dataset::open(&self.dataset)?;
        let piece =
            PieceId::new(&self.piece).map_err(|m| format!("--piece {}: {m}", self.piece))?;
        let sources = self.motion.iter().map(|m| MotionSource::parse(m)).collect();
        Ok((dataset, piece, sources))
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

pub fn run(args: ViewArgs) -> CommandResult {
    let _claim = super::claim_file(&args.out, args.force, "tipiano view")?;
    let (dataset, piece, sources) = args.shown.open()?;
    let summary =
        scene::view::Pages::read(&dataset, args.fingering)?.write(&piece, &sources, &args.out)?;
    if args.json {
        return print_json(&summary);
    }
    outln!(
        "wrote {} ({:.1} MB): {}, {} frames, {} notes; open it in a browser (FILE.html#t=12.5 opens at 12.5 s, &layout=overlay overlays two motions)",
        args.out.display(),
        summary.bytes as f64 / 1e6,
        summary.motions.join(" and "),
        summary.frames,
        summary.notes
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
