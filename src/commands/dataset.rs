//! `tipiano dataset …`: validate a dataset; print the on-disk contract.

use super::{CommandResult, print_json};
use crate::output::outln;
use clap::Subcommand;
use data_schema::dataset::Dataset;
use data_schema::units::m_to_mm;
use data_schema::validate;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum DatasetCommand {
    /// Read and validate every table of a dataset, and check them against each other.
    /// Exits 1 with the file, row or line and field of the first problem.
    Check {
        /// The dataset folder (holding dataset.json).
        dir: PathBuf,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print the columns of every table (see data_schema/README.md for the whole contract).
    Schema {
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: DatasetCommand) -> CommandResult {
    match command {
        DatasetCommand::Check { dir, json } => check(dir, json),
        DatasetCommand::Schema { json } => schema(json),
    }
}

fn check(dir: PathBuf, json: bool) -> CommandResult {
    let dataset = Dataset::open(&dir)?;
    let report = validate::check(&dataset)?;
    if json {
        return print_json(&report);
    }
    let count = |n: Option<usize>| n.map_or("–".to_string(), |n| n.to_string());
    outln!(
        "dataset {} ({:?}, {}): valid",
        report.name,
        report.source,
        dataset.info().fps
    );
    outln!(
        "  pieces          {} ({:.2} h)",
        report.pieces,
        report.hours
    );
    outln!("  notes           {}", report.notes);
    outln!("  fingered notes  {}", count(report.fingered_notes));
    outln!("  truth fingering {}", count(report.truth_fingered_notes));
    outln!("  gestures        {}", count(report.gestures));
    outln!("  truth gestures  {}", count(report.truth_gestures));
    outln!("  prior entries   {}", count(report.prior_entries));
    outln!("  frame matrices  {} pieces", report.frame_fingering_pieces);
    outln!("  pedal events    {}", count(report.pedal_events));
    match report.splits {
        Some([train, val, test]) => {
            outln!("  splits          {train} train / {val} val / {test} test")
        }
        None => outln!("  splits          – (run `tipiano split`)"),
    }
    outln!(
        "  motion          {} pieces, {} frames per hand",
        report.motion_pieces,
        report.motion_frames
    );
    outln!("  truth           {} pieces", report.truth_pieces);
    outln!("  midi            {} pieces", report.midi_pieces);
    match &report.piano {
        Some(p) => outln!(
            "  piano           {} key meshes, {:.1} mm wide",
            p.keys,
            m_to_mm(p.width_m)
        ),
        None => outln!("  piano           – (no piano/ folder: the standard keyboard applies)"),
    }
    if report.proposals_of_the_other_hand > 0 {
        outln!(
            "note: {} automatic proposals give a note a finger of the other hand than notes.parquet \
             does: review them (`annot queue`)",
            report.proposals_of_the_other_hand
        );
    }
    if report.prior_commit_pending {
        outln!(
            "note: a prior build's committed pair waits in {}/.tipiano-commit/ (the build stopped \
             after its commit, and this user cannot move it into place): it was checked there; \
             the next writer moves it",
            dataset.root().display()
        );
    }
    Ok(())
}

fn schema(json: bool) -> CommandResult {
    let tables = &data_schema::tables::ALL;
    if json {
        let map: serde_json::Map<String, serde_json::Value> = tables
            .iter()
            .map(|t| {
                (
                    t.file.to_string(),
                    serde_json::to_value(t.columns).expect("specs serialise"),
                )
            })
            .collect();
        return print_json(&map);
    }
    outln!("schema version {}", data_schema::SCHEMA_VERSION);
    for table in tables {
        outln!("\n{}  (written by {})", table.file, table.written_by);
        for c in table.columns {
            let null = if c.nullable { "nullable" } else { "" };
            outln!(
                "  {:<20} {:<8} {:<8} {}",
                c.name,
                c.data_type,
                null,
                c.meaning
            );
        }
    }
    Ok(())
}
