//! `tipiano prior …`: build the fingertip position prior from the training split; show it.

use super::{CommandResult, parse_choice, pieces_bar, print_json};
use clap::Subcommand;
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::Choice;
use data_schema::units::m_to_mm;
use prior::Prior;
use prior::build::{BuildOptions, build, training_pieces};
use std::path::PathBuf;
use std::time::Instant;

/// The paper's figures for the FürElise prior, printed beside ours.
const PAPER_COVERAGE: usize = 735;
const PAPER_SIGMA_MM: [f32; 3] = [16.3, 11.4, 7.7];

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
        #[arg(long, default_value = "best", value_parser = parse_choice)]
        fingering: Choice,
        /// Entries measured from fewer frames are interpolated from neighbouring keys.
        #[arg(long, default_value_t = 10)]
        min_count: u32,
        /// Also read val and test pieces (experiments only: the prior then knows them).
        #[arg(long)]
        allow_leakage: bool,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Coverage and spread of a built prior next to the paper's, and an SVG heatmap.
    Show {
        /// The dataset folder.
        #[arg(long)]
        dataset: PathBuf,
        /// Where to write the heatmap (default: prior.svg in the dataset).
        #[arg(long)]
        svg: Option<PathBuf>,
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
            let bar = pieces_bar("prior", pieces.len());
            let started = Instant::now();
            let options = BuildOptions {
                fingering,
                min_count,
                allow_leakage,
            };
            let prior = build(&dataset, &pieces, &options, || bar.inc(1))?;
            prior.write(&dataset.prior_path())?;
            bar.finish_and_clear();
            let seconds = started.elapsed().as_secs_f64();
            if json {
                return print_json(&summary(&prior, Some(seconds)));
            }
            println!(
                "wrote {} from {} training pieces in {seconds:.1} s ({} fingering)",
                dataset.prior_path().display(),
                pieces.len(),
                fingering.as_str()
            );
            print_summary(&prior);
            Ok(())
        }
        PriorCommand::Show { dataset, svg, json } => {
            let dataset = Dataset::open(&dataset)?;
            let prior = Prior::read(&dataset.prior_path())?;
            let svg = svg.unwrap_or_else(|| dataset.root().join("prior.svg"));
            data_schema::atomic::write_bytes_atomic(
                &svg,
                prior::heatmap::render(&prior).as_bytes(),
            )?;
            if json {
                let mut s = summary(&prior, None);
                s["svg"] = serde_json::json!(svg);
                return print_json(&s);
            }
            print_summary(&prior);
            println!("heatmap: {}", svg.display());
            Ok(())
        }
    }
}

fn summary(prior: &Prior, seconds: Option<f64>) -> serde_json::Value {
    let (covered, sigma) = prior.coverage();
    serde_json::json!({
        "entries": prior.entries.len(),
        "measured": covered,
        "interpolated": prior.entries.iter().filter(|e| e.basis == data_schema::tables::prior::Basis::Interpolated).count(),
        "sigma_mm": sigma.to_array().map(m_to_mm),
        "paper": { "measured": PAPER_COVERAGE, "sigma_mm": PAPER_SIGMA_MM },
        "hover_mm": prior.extras.hands.iter().map(|h| m_to_mm(h.hover_z)).collect::<Vec<_>>(),
        "info": prior.extras.info,
        "seconds": seconds,
    })
}

/// Coverage and σ beside the paper's figures.
pub fn print_summary(prior: &Prior) {
    let (covered, sigma) = prior.coverage();
    let total = prior.entries.len();
    println!("                      this prior       paper (FürElise)");
    println!(
        "  entries n ≥ {:<3}     {covered:>4} / {total}       {PAPER_COVERAGE} / 880",
        prior.extras.info.min_count
    );
    for (axis, ours, theirs) in [
        ("x", sigma.x, PAPER_SIGMA_MM[0]),
        ("y", sigma.y, PAPER_SIGMA_MM[1]),
        ("z", sigma.z, PAPER_SIGMA_MM[2]),
    ] {
        println!(
            "  mean σ{axis}              {:>6.1} mm        {theirs:.1} mm",
            m_to_mm(ours)
        );
    }
    println!(
        "  hover height        L {:.1} mm, R {:.1} mm",
        m_to_mm(prior.hand(data_schema::Hand::Left).hover_z),
        m_to_mm(prior.hand(data_schema::Hand::Right).hover_z)
    );
}
