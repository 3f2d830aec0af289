//! `tipiano prior …`: build the fingertip position prior from the training split; show it.

use super::{CommandResult, parse_choice, pieces_bar, print_json};
use crate::output::outln;
use clap::Subcommand;
use data_schema::Hand;
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::Choice;
use prior::Prior;
use prior::build::{BuildOptions, build_into, training_pieces};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum PriorCommand {
    /// Per (hand, finger, key) fingertip statistics from the training split's captured
    /// motion, plus hover height, lateral finger offsets and wrist offsets per region.
    /// Writes prior.parquet and prior.json in the dataset.
    Build {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Which fingering says which finger pressed a key: best, truth, rule, human.
        #[arg(long, default_value = BuildOptions::default().fingering.as_str(), value_parser = parse_choice)]
        fingering: Choice,
        /// Entries measured from fewer frames are interpolated from neighbouring keys.
        #[arg(long, default_value_t = BuildOptions::default().min_count)]
        min_count: u32,
        /// Also read val and test pieces (experiments only: the prior then knows them).
        #[arg(long)]
        allow_leakage: bool,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Coverage and spread of a built prior next to the paper's; with --svg, a heatmap.
    Show {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Also draw the heatmap into this SVG file (outside the dataset's own files).
        #[arg(long)]
        svg: Option<PathBuf>,
        /// Replace the --svg file if it exists.
        #[arg(long, requires = "svg")]
        force: bool,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: PriorCommand) -> CommandResult {
    match command {
        PriorCommand::Build {
            dataset,
            fingering,
            min_count,
            allow_leakage,
            json,
        } => {
            let dataset = Dataset::open(&dataset)?;
            let pieces = training_pieces(&dataset, allow_leakage)?;
            let options = BuildOptions {
                fingering,
                min_count,
                allow_leakage,
            };
            let bar = pieces_bar("prior", pieces.len());
            let built = build_into(&dataset, &pieces, &options, || bar.inc(1))?;
            bar.finish_and_clear();
            let summary = built.prior.summary(Some(built.seconds));
            if json {
                return print_json(&summary);
            }
            outln!(
                "wrote {} from {} training pieces in {:.1} s ({} fingering)",
                dataset.prior_path().display(),
                pieces.len(),
                built.seconds,
                fingering.as_str()
            );
            print_summary(&summary);
            Ok(())
        }
        PriorCommand::Show {
            dataset,
            svg,
            force,
            json,
        } => {
            let _claim = svg
                .as_ref()
                .map(|svg| super::claim_file(svg, force, "tipiano prior show"))
                .transpose()?;
            let dataset = Dataset::open(&dataset)?;
            let prior = Prior::read(&dataset.prior_path())?;
            if let Some(svg) = &svg {
                prior::heatmap::write(&prior, svg)?;
            }
            let summary = prior.summary(None);
            if json {
                return print_json(&Shown { summary, svg });
            }
            print_summary(&summary);
            if let Some(svg) = &svg {
                outln!("heatmap: {}", svg.display());
            }
            if data_schema::durable::paired::pending(dataset.root()) {
                outln!(
                    "note: read the prior a stopped build committed, where it waits in \
                     .tipiano-commit/ (this user cannot move it into place)"
                );
            }
            Ok(())
        }
    }
}

/// `prior show --json`: the summary and where the heatmap went.
#[derive(serde::Serialize)]
struct Shown {
    #[serde(flatten)]
    summary: prior::Summary,
    svg: Option<PathBuf>,
}

/// Coverage and σ beside the paper's figures.
pub fn print_summary(summary: &prior::Summary) {
    let paper = summary.paper;
    outln!("                      this prior       paper (FürElise)");
    outln!(
        "  entries n ≥ {:<3}     {:>4} / {}       {} / 880",
        summary.info.min_count,
        summary.measured,
        summary.entries,
        paper.measured
    );
    for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
        outln!(
            "  mean σ{axis}              {:>6.1} mm        {:.1} mm",
            summary.sigma_mm[i],
            paper.sigma_mm[i]
        );
    }
    outln!(
        "  hover height        L {:.1} mm, R {:.1} mm",
        summary.hover_mm[Hand::Left.index()],
        summary.hover_mm[Hand::Right.index()]
    );
}
