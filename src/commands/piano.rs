//! `tipiano piano …`: write the standard key meshes; show key geometry.

use super::{CommandResult, print_json};
use crate::output::outln;
use clap::Subcommand;
use data_schema::keyboard::Keyboard;
use data_schema::mesh::PianoMesh;
use data_schema::units::m_to_mm;
use data_schema::validate::MeshReport;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum PianoCommand {
    /// Write the 88 standard key meshes as closed OBJ meshes 0.obj … 87.obj (Y-up, like
    /// FürElise's piano_meshes/), then read them back and check them.
    Mesh {
        /// Folder to write into (created if needed; one that holds files only with --force).
        #[arg(long, required_unless_present = "dataset", conflicts_with = "dataset")]
        out: Option<PathBuf>,
        /// Or the dataset whose `piano/` they become (one without key meshes of its own).
        #[arg(long)]
        dataset: Option<PathBuf>,
        /// Write into an --out folder that holds files (its files of the same names are
        /// replaced).
        #[arg(long, requires = "out")]
        force: bool,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print each key's geometry: outline extent, centre line, rest height, travel.
    Info {
        /// A folder of key meshes (ours or FürElise's piano_meshes/); default: the standard keyboard.
        #[arg(long)]
        mesh: Option<PathBuf>,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: PianoCommand) -> CommandResult {
    match command {
        PianoCommand::Mesh {
            out,
            dataset,
            force,
            json,
        } => mesh(out, dataset, force, json),
        PianoCommand::Info { mesh, json } => info(mesh, json),
    }
}

fn mesh(out: Option<PathBuf>, dataset: Option<PathBuf>, force: bool, json: bool) -> CommandResult {
    let command = "tipiano piano mesh";
    let (out, _claim) = match (out, dataset) {
        (Some(out), _) => {
            let claim = data_schema::output::claim(
                &out,
                data_schema::output::Output::Folder,
                force,
                command,
            )?;
            (out, Some(claim))
        }
        (None, Some(dataset)) => {
            let dataset = data_schema::dataset::Dataset::open(&dataset)?;
            let dir = dataset.piano_dir();
            if dir.exists() {
                return Err(format!(
                    "{} exists: the dataset has key meshes of its own, which are never replaced",
                    dir.display()
                )
                .into());
            }
            (dir, None)
        }
        (None, None) => return Err("give --out or --dataset".into()),
    };
    let written = PianoMesh::standard().write_dir(&out)?;
    // Check what is on disk, not what is in memory: the files are the product.
    let report = MeshReport::of(&PianoMesh::read_dir(&out)?, &out)?;
    if json {
        return print_json(&report);
    }
    outln!(
        "wrote {} key meshes: {} … {}",
        written.len(),
        written[0].display(),
        written[written.len() - 1].display()
    );
    outln!("  triangles      {}", report.triangles);
    outln!(
        "  checked        {} closed meshes in key order",
        report.keys
    );
    outln!(
        "  keyboard width {:.1} mm (A0 low edge to C8 high edge)",
        m_to_mm(report.width_m)
    );
    outln!("  convention     Y-up OBJ in metres: file (x, y, z) = piano (x, z, -y)");
    Ok(())
}

#[derive(serde::Serialize)]
struct KeyRow {
    key: usize,
    name: String,
    midi: u8,
    black: bool,
    x_min_mm: f32,
    x_max_mm: f32,
    y_min_mm: f32,
    y_max_mm: f32,
    centre_y_mm: f32,
    top_z_mm: f32,
    travel_mm: f32,
    corners: usize,
}

fn info(mesh: Option<PathBuf>, json: bool) -> CommandResult {
    let keyboard = match &mesh {
        Some(dir) => PianoMesh::read_dir(dir)?.keyboard()?,
        None => Keyboard::standard(),
    };
    let rows: Vec<KeyRow> = keyboard
        .keys()
        .iter()
        .map(|shape| {
            let (min, max) = shape.outline.bounds();
            KeyRow {
                key: shape.key.index(),
                name: shape.key.name(),
                midi: shape.key.midi(),
                black: shape.key.is_black(),
                x_min_mm: m_to_mm(min.x),
                x_max_mm: m_to_mm(max.x),
                y_min_mm: m_to_mm(min.y),
                y_max_mm: m_to_mm(max.y),
                centre_y_mm: m_to_mm(shape.centre_y()),
                top_z_mm: m_to_mm(shape.top_z),
                travel_mm: m_to_mm(shape.travel),
                corners: shape.outline.points().len(),
            }
        })
        .collect();
    if json {
        return print_json(&rows);
    }
    outln!(
        "{:>3} {:<4} {:>4} {:<5} {:>15} {:>17} {:>8} {:>6} {:>6} {:>7}",
        "key",
        "name",
        "midi",
        "color",
        "x mm",
        "y mm",
        "centre",
        "top",
        "travel",
        "corners"
    );
    for r in &rows {
        outln!(
            "{:>3} {:<4} {:>4} {:<5} {:>6.1} – {:>6.1} {:>7.1} – {:>7.1} {:>8.2} {:>6.2} {:>6.1} {:>7}",
            r.key,
            r.name,
            r.midi,
            if r.black { "black" } else { "white" },
            r.x_min_mm,
            r.x_max_mm,
            r.y_min_mm,
            r.y_max_mm,
            r.centre_y_mm,
            r.top_z_mm,
            r.travel_mm,
            r.corners
        );
    }
    Ok(())
}
