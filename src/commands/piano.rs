//! `tipiano piano …`: write the standard key meshes; show key geometry; compare two keyboards.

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
    /// Key by key, how keyboard B differs from keyboard A (B − A, mm): outline extents, centre
    /// line, rest height; then the largest differences of white and black keys.
    Compare {
        /// A folder of key meshes, or `standard`.
        a: String,
        /// Another, or `standard`.
        b: String,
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
        PianoCommand::Compare { a, b, json } => compare(&a, &b, json),
    }
}

fn mesh(out: Option<PathBuf>, dataset: Option<PathBuf>, force: bool, json: bool) -> CommandResult {
    let command = "tipiano piano mesh";
    let (out, _claim) = match (out, dataset) {
        (Some(out), _) => {
            let claim = data_schema::durable::output::claim(
                &out,
                data_schema::durable::output::Output::Folder,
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
    let report = MeshReport::of(&PianoMesh::read_dir(&out)?);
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

/// `standard`, or a folder of key meshes: the keyboard and how far its meshes were moved to put
/// the white tops at z = 0.
fn keyboard_of(spec: &str) -> Result<(Keyboard, f32), data_schema::DataError> {
    if spec == "standard" {
        return Ok((Keyboard::standard(), 0.0));
    }
    let piano = PianoMesh::read_dir(std::path::Path::new(spec))?;
    Ok((piano.keyboard(), piano.z_shift))
}

#[derive(serde::Serialize)]
struct Compared {
    a: String,
    b: String,
    /// How far each folder's meshes were moved to put their white tops at z = 0, mm.
    z_shift_mm: [f32; 2],
    keys: Vec<DifferenceMm>,
    /// The largest absolute difference of any figure, white keys and black keys, mm.
    largest_white_mm: f32,
    largest_black_mm: f32,
}

#[derive(serde::Serialize)]
struct DifferenceMm {
    key: usize,
    name: String,
    x_min_mm: f32,
    x_max_mm: f32,
    y_min_mm: f32,
    y_max_mm: f32,
    centre_y_mm: f32,
    top_z_mm: f32,
}

fn compare(a: &str, b: &str, json: bool) -> CommandResult {
    let ((ka, za), (kb, zb)) = (keyboard_of(a)?, keyboard_of(b)?);
    let differences = ka.compare(&kb);
    let largest = |black: bool| {
        differences
            .iter()
            .filter(|d| d.key.is_black() == black)
            .map(|d| m_to_mm(d.largest()))
            .fold(0.0f32, f32::max)
    };
    let report = Compared {
        a: a.to_string(),
        b: b.to_string(),
        z_shift_mm: [m_to_mm(za), m_to_mm(zb)],
        keys: differences
            .iter()
            .map(|d| DifferenceMm {
                key: d.key.index(),
                name: d.key.name(),
                x_min_mm: m_to_mm(d.x_min),
                x_max_mm: m_to_mm(d.x_max),
                y_min_mm: m_to_mm(d.y_min),
                y_max_mm: m_to_mm(d.y_max),
                centre_y_mm: m_to_mm(d.centre_y),
                top_z_mm: m_to_mm(d.top_z),
            })
            .collect(),
        largest_white_mm: largest(false),
        largest_black_mm: largest(true),
    };
    if json {
        return print_json(&report);
    }
    outln!("{b} minus {a}, mm (each keyboard with its white key tops at z = 0)");
    outln!(
        "{:>3} {:<4} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "key",
        "name",
        "x min",
        "x max",
        "y min",
        "y max",
        "centre",
        "top"
    );
    for r in &report.keys {
        outln!(
            "{:>3} {:<4} {:>+8.2} {:>+8.2} {:>+8.2} {:>+8.2} {:>+8.2} {:>+8.2}",
            r.key,
            r.name,
            r.x_min_mm,
            r.x_max_mm,
            r.y_min_mm,
            r.y_max_mm,
            r.centre_y_mm,
            r.top_z_mm
        );
    }
    outln!(
        "largest difference: white keys {:.2} mm, black keys {:.2} mm; white tops moved {:+.2} mm \
         ({a}) and {:+.2} mm ({b}) to z = 0",
        report.largest_white_mm,
        report.largest_black_mm,
        report.z_shift_mm[0],
        report.z_shift_mm[1]
    );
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
    /// The rest height as the mesh file has it, before the shift that puts the white tops at
    /// z = 0.
    stored_top_z_mm: f32,
    travel_mm: f32,
    corners: usize,
}

fn info(mesh: Option<PathBuf>, json: bool) -> CommandResult {
    let (keyboard, z_shift) = match &mesh {
        Some(dir) => keyboard_of(&dir.to_string_lossy())?,
        None => (Keyboard::standard(), 0.0),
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
                stored_top_z_mm: m_to_mm(shape.top_z - z_shift),
                travel_mm: m_to_mm(shape.travel),
                corners: shape.outline.points().len(),
            }
        })
        .collect();
    if json {
        return print_json(&rows);
    }
    if z_shift != 0.0 {
        outln!(
            "the meshes' white key tops were at {:.2} mm: moved {:+.2} mm to z = 0 (`stored` is the height in the files)",
            -m_to_mm(z_shift),
            m_to_mm(z_shift)
        );
    }
    outln!(
        "{:>3} {:<4} {:>4} {:<5} {:>15} {:>17} {:>8} {:>6} {:>7} {:>6} {:>7}",
        "key",
        "name",
        "midi",
        "color",
        "x mm",
        "y mm",
        "centre",
        "top",
        "stored",
        "travel",
        "corners"
    );
    for r in &rows {
        outln!(
            "{:>3} {:<4} {:>4} {:<5} {:>6.1} – {:>6.1} {:>7.1} – {:>7.1} {:>8.2} {:>6.2} {:>7.2} {:>6.1} {:>7}",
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
            r.stored_top_z_mm,
            r.travel_mm,
            r.corners
        );
    }
    Ok(())
}
