//! Seeded fuzzing of the readers of untrusted bytes: MIDI, PIG, pickles, OBJ key meshes, review
//! files, Parquet tables (notes, motion, fingering), and the model cards and ONNX graphs
//! `--models` points at (whole, and the walk over a graph's names that comes first).
//!
//! What it is not: coverage-guided (cargo-fuzz needs a nightly toolchain these machines do
//! not have). Instead a seeded mutator works over real files — the test fixtures — so every
//! input is close to something a reader accepts, where the interesting mistakes are: flipped
//! bits, bytes inserted or deleted, chunks duplicated or spliced from another file, lengths
//! and counts replaced by extremes. The same seed gives the same inputs, so a crash found is
//! a crash reproduced; each one becomes a test with its input.
//!
//! A target passes an input when its reader returns — `Ok` or a clear `Err` — without
//! panicking and within [`SLOW`].
#![deny(missing_docs)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// An input taking longer than this is reported as a hang.
pub const SLOW: Duration = Duration::from_secs(1);

/// A reader under test.
pub struct Target {
    /// Its name on the command line.
    pub name: &'static str,
    /// Real files to mutate.
    pub seeds: Vec<Vec<u8>>,
    /// Reads one input; must not panic.
    pub read: fn(&[u8]),
}

/// The fixtures folder of the repository.
fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures")
}

fn files(dir: &Path, ext: &str) -> Vec<Vec<u8>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    paths.retain(|p| p.extension().is_some_and(|e| e == ext));
    paths.sort();
    paths.iter().filter_map(|p| std::fs::read(p).ok()).collect()
}

fn read_midi(bytes: &[u8]) {
    let _ = import::midi::decode(bytes, Path::new("fuzz.mid"));
}

fn read_pig(bytes: &[u8]) {
    let _ = import::pig::parse(&String::from_utf8_lossy(bytes), Path::new("fuzz.txt"));
}

fn read_pickle(bytes: &[u8]) {
    // As the FürElise importer reads one: the joints of each hand as an array.
    if let Ok(root) = import::pickle::load(bytes) {
        for side in ["left", "right"] {
            if let Some(joints) = root.get(side).and_then(|h| h.get("joints")) {
                let _ = joints.ndarray();
            }
        }
    }
}

fn read_obj(bytes: &[u8]) {
    let key = data_schema::Key::C4;
    if let Ok(mesh) = data_schema::mesh::KeyMesh::from_obj(
        key,
        &String::from_utf8_lossy(bytes),
        Path::new("fuzz.obj"),
    ) {
        let _ = mesh.shape();
        let _ = mesh.unmatched_edges();
    }
}

thread_local! {
    /// Where each input is put for the readers that read files: one folder per thread, reused.
    static INPUT: tempfile::TempDir = tempfile::tempdir().expect("a temporary folder");
}

/// The test fixtures' R1 cards, and the real one shipped in `models/`.
fn r1_cards() -> Vec<Vec<u8>> {
    let f = fixtures();
    [
        "models/huge/r1.json",
        "models/embedded/r1.json",
        "../../models/r1.json",
    ]
    .iter()
    .filter_map(|p| std::fs::read(f.join(p)).ok())
    .collect()
}

/// The test fixtures' tiny R1 graphs (the shipped one is too large to load 10⁴ times a burst).
fn r1_graphs() -> Vec<Vec<u8>> {
    let f = fixtures();
    ["models/huge/r1.onnx", "models/embedded/r1.onnx"]
        .iter()
        .filter_map(|p| std::fs::read(f.join(p)).ok())
        .collect()
}

/// Loads R1 from `card` and `graph` as `synth` does (card against the wanted inputs, file
/// against the card) and, where that succeeds, runs one window of zeros through it.
fn load_r1(card: &[u8], graph: &[u8]) {
    INPUT.with(|dir| {
        std::fs::write(dir.path().join("r1.json"), card).expect("the card is written");
        std::fs::write(dir.path().join("r1.onnx"), graph).expect("the model is written");
        let inputs = [
            ("tips", 15),
            ("fingering", synth::features::FINGERING_WIDTH),
        ];
        let loaded = synth::model::Network::load(
            &onnx::store::ModelStore::Dir(dir.path().to_path_buf()),
            "r1",
            synth::model::Backend::Tract,
            &inputs,
            ("residual", 15),
        );
        if let Ok(mut network) = loaded {
            let window = synth::window::LEN;
            let zeros = inputs.iter().map(|(_, w)| vec![0.0; window * w]).collect();
            let _ = network.run(1, zeros);
        }
    });
}

/// A mutated card with the fixture's tiny R1 graph.
fn read_card(bytes: &[u8]) {
    let graph = std::fs::read(fixtures().join("models/huge/r1.onnx")).unwrap_or_default();
    load_r1(bytes, &graph);
}

/// A mutated ONNX graph with the fixture's R1 card, which records the mutated graph's hash:
/// otherwise the hash check would refuse nearly every input before the graph is parsed.
fn read_onnx(bytes: &[u8]) {
    let card = std::fs::read(fixtures().join("models/huge/r1.json")).unwrap_or_default();
    let mut card: serde_json::Value = serde_json::from_slice(&card).unwrap_or_default();
    if let Some(fields) = card.as_object_mut() {
        fields.insert("sha256".into(), onnx::store::sha256(bytes).into());
    }
    load_r1(card.to_string().as_bytes(), bytes);
}

/// A mutated ONNX graph walked for its tensor names as `synth` does before ort sees a file
/// ([`onnx::onnx_names`]): the walk that once made a list of 3.2 GB for a file padded with
/// zeros. Its seeds include such a padded graph.
fn read_onnx_names(bytes: &[u8]) {
    let _ = onnx::onnx_names::name_with_nul(bytes);
}

/// The R1 graphs, and the first of them padded with 4 MiB of zeros and of `0xff` bytes (as a
/// file cut or padded by a broken copy is).
fn padded_graphs() -> Vec<Vec<u8>> {
    let mut seeds = r1_graphs();
    if let Some(first) = seeds.first().cloned() {
        for pad in [0u8, 0xff] {
            let mut padded = first.clone();
            padded.resize(first.len() + (4 << 20), pad);
            seeds.push(padded);
        }
    }
    seeds
}

/// A mutated `notes` table, read as every command reads one (polars, then the column checks).
fn read_parquet(bytes: &[u8]) {
    let path = input_file("notes.parquet", bytes);
    let _ = data_schema::tables::notes::read(&path);
}

/// Writes `path` with `bytes` in this thread's input folder and returns the path.
fn input_file(name: &str, bytes: &[u8]) -> PathBuf {
    INPUT.with(|dir| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).expect("the input is written");
        path
    })
}

/// A mutated `motion` table, read as a scoring command reads one (the fingertips, every other
/// column checked from its statistics or decoded) and as `dataset check` reads it.
fn read_motion(bytes: &[u8]) {
    let path = input_file("motion.parquet", bytes);
    let _ = data_schema::tables::motion::read_joints(&path, &data_schema::Joint::fingertips());
    let _ = data_schema::tables::motion::read(&path);
}

/// A mutated `fingering` table, read as every command reads one.
fn read_fingering(bytes: &[u8]) {
    let path = input_file("fingering.parquet", bytes);
    let _ = data_schema::tables::fingering::read(&path);
}

/// The table fixture `name`, and the same table rewritten by Tipiano's own writer (Polars,
/// whose statistics the motion reader trusts): both kinds of file a reader meets.
fn table_seeds<T>(
    name: &str,
    read: fn(&Path) -> Result<T, data_schema::DataError>,
    write: impl Fn(&Path, &T) -> Result<(), data_schema::DataError>,
) -> Vec<Vec<u8>> {
    let fixture = fixtures().join("parquet").join(name);
    let mut seeds: Vec<Vec<u8>> = std::fs::read(&fixture).into_iter().collect();
    if let Ok(table) = read(&fixture) {
        let ours = INPUT.with(|dir| dir.path().join(format!("ours-{name}")));
        if write(&ours, &table).is_ok() {
            seeds.extend(std::fs::read(&ours));
        }
    }
    seeds
}

/// A one-piece simulated dataset, extracted, and review files of its most doubtful notes as
/// `annot queue` writes them: the dataset the `review` target checks its inputs against, and
/// its seeds. Built once per thread, the same on every run (a seeded corpus).
struct Review {
    _dir: tempfile::TempDir,
    dataset: data_schema::dataset::Dataset,
    lock: data_schema::durable::lock::ReadLock,
    seeds: Vec<Vec<u8>>,
}

impl Review {
    fn new() -> Result<Review, data_schema::DataError> {
        use annot::queue::{QueueOptions, queue};
        use data_schema::tables::fingering::ReviewPass;
        let dir = tempfile::tempdir().map_err(|e| data_schema::DataError::file("tmp", e))?;
        let root = dir.path().join("sim");
        let options = corpus::generate::CorpusOptions {
            pieces: 1,
            pianists: 1,
            seed: 5,
            noise: corpus::noise::NoiseModel::load("furelise")
                .map_err(|e| data_schema::DataError::invalid("furelise", e))?,
            noise_name: "furelise".into(),
            midi: Vec::new(),
            midi_period: data_schema::tables::metadata::Period::Classical,
        };
        corpus::generate::generate(&root, &options, &|| {})?;
        let dataset = data_schema::dataset::Dataset::open(&root)?;
        let lock = data_schema::durable::lock::WriteLock::acquire(&dataset, "fuzz review")?;
        let pieces = dataset.pieces(None)?;
        let extract = annot::extract::ExtractOptions {
            motion: data_schema::dataset::MotionSource::Captured,
        };
        annot::extract::run(&dataset, &lock, &pieces, &extract, || {})?;
        let file = dir.path().join("q.csv");
        let options = QueueOptions {
            pass: ReviewPass::R1,
            below: 1.0,
            max: Some(30),
            pieces: Vec::new(),
            views: false,
        };
        queue(
            &dataset,
            &data_schema::durable::lock::Access::Write(lock),
            &options,
            &file,
        )?;
        let lock = data_schema::durable::lock::ReadLock::acquire(&dataset)?;
        let plain = std::fs::read(&file).map_err(|e| data_schema::DataError::file(&file, e))?;
        let text = String::from_utf8_lossy(&plain);
        // As a reviewer hands it back: fingers (of the note's own hand, as `apply` asks),
        // hands and comments filled in on some rows, `ok` and `?` on others, the rest blank.
        let hands: std::collections::HashMap<(String, String), &str> =
            data_schema::tables::notes::read(&dataset.notes_path())?
                .iter()
                .map(|n| {
                    let hand = n.hand.map_or("", data_schema::Hand::letter);
                    ((n.piece_id.to_string(), n.note_id.to_string()), hand)
                })
                .collect();
        let mut reviewed = String::new();
        for (i, line) in text.lines().enumerate() {
            let mut cells: Vec<&str> = line.split(',').collect();
            if i > 0 && i % 3 == 0 && cells.len() >= 19 {
                let note = (cells[1].to_string(), cells[2].to_string());
                cells[15] = hands.get(&note).copied().unwrap_or("R");
                cells[16] = ["1", "2", "3", "4", "5"][i % 5];
                cells[17] = "\"looks like 3, \"\"see bar 4\"\"\"";
            } else if i > 0 && i % 3 == 1 && cells.len() >= 19 {
                let note = (cells[1].to_string(), cells[2].to_string());
                let own_hand = hands
                    .get(&note)
                    .is_none_or(|h| h.is_empty() || *h == cells[7]);
                cells[16] = if i % 2 == 0 && own_hand { "ok" } else { "?" };
            }
            reviewed.push_str(&cells.join(","));
            reviewed.push('\n');
        }
        // As a spreadsheet in a European locale saves it.
        let semicolons = reviewed.replace(',', ";");
        Ok(Review {
            _dir: dir,
            dataset,
            lock,
            seeds: vec![plain, reviewed.into_bytes(), semicolons.into_bytes()],
        })
    }
}

thread_local! {
    static REVIEW: Review = Review::new().expect("the review target's dataset is built");
}

/// Who checks the review target's inputs.
fn review_options() -> annot::apply::ApplyOptions {
    annot::apply::ApplyOptions {
        reviewer: "fuzz".into(),
        pass: data_schema::tables::fingering::ReviewPass::R1,
        at: data_schema::Timestamp::parse("2026-12-16T00:00:00Z").expect("a time"),
    }
}

/// A mutated review file, validated against the dataset as `annot apply --check` does.
fn read_review(bytes: &[u8]) {
    let path = input_file("review.csv", bytes);
    REVIEW.with(|review| {
        let _ = annot::apply::check(&review.dataset, &review.lock, &path, &review_options());
    });
}

/// Every target, with its seeds read from the fixtures.
pub fn targets() -> Vec<Target> {
    let f = fixtures();
    let mut pickles = Vec::new();
    for piece in ["000", "001"] {
        if let Ok(b) = std::fs::read(f.join(format!("furelise/release/dataset/{piece}/motion.pkl")))
        {
            pickles.push(b);
        }
    }
    let meshes: Vec<Vec<u8>> = [
        data_schema::Key::C4,
        data_schema::Key::new(40).expect("C#4"),
    ]
    .into_iter()
    .map(|k| {
        data_schema::mesh::PianoMesh::standard()
            .key(k)
            .to_obj()
            .into_bytes()
    })
    .collect();
    vec![
        Target {
            name: "midi",
            seeds: files(&f.join("performances"), "mid"),
            read: read_midi,
        },
        Target {
            name: "pig",
            seeds: files(&f.join("beringer"), "txt")
                .into_iter()
                .take(8)
                .collect(),
            read: read_pig,
        },
        Target {
            name: "pickle",
            seeds: pickles,
            read: read_pickle,
        },
        Target {
            name: "obj",
            seeds: meshes,
            read: read_obj,
        },
        Target {
            name: "card",
            seeds: r1_cards(),
            read: read_card,
        },
        Target {
            name: "onnx",
            seeds: r1_graphs(),
            read: read_onnx,
        },
        Target {
            name: "onnx-names",
            seeds: padded_graphs(),
            read: read_onnx_names,
        },
        Target {
            name: "review",
            seeds: REVIEW.with(|r| r.seeds.clone()),
            read: read_review,
        },
        Target {
            name: "parquet",
            seeds: files(&f.join("parquet"), "parquet")
                .into_iter()
                .filter(|bytes| !is_table_seed(bytes))
                .collect(),
            read: read_parquet,
        },
        Target {
            name: "motion",
            seeds: table_seeds(
                "motion_plain_v1.parquet",
                data_schema::tables::motion::read,
                data_schema::tables::motion::write,
            ),
            read: read_motion,
        },
        Target {
            name: "fingering",
            seeds: table_seeds(
                "fingering_zstd_v2.parquet",
                data_schema::tables::fingering::read,
                |p, rows| data_schema::tables::fingering::write(p, rows),
            ),
            read: read_fingering,
        },
    ]
}

/// Whether `bytes` are one of the motion or fingering fixtures (the `parquet` target keeps to
/// `notes` tables; those two have targets of their own).
fn is_table_seed(bytes: &[u8]) -> bool {
    let f = fixtures().join("parquet");
    ["motion_plain_v1.parquet", "fingering_zstd_v2.parquet"]
        .iter()
        .any(|name| std::fs::read(f.join(name)).is_ok_and(|b| b == bytes))
}

/// xorshift64*: small, seeded, the same on every machine.
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    /// The next value.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// A value in `0..n` (`n` > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Values that break lengths and counts.
const EXTREMES: [u64; 8] = [0, 1, 0x7f, 0x80, 0xff, 0xffff, 0x7fff_ffff, u64::MAX];

/// One input: `seeds[i]` changed in one to four ways.
pub fn mutate(seeds: &[Vec<u8>], rng: &mut Rng) -> Vec<u8> {
    let mut out = seeds[rng.below(seeds.len())].clone();
    for _ in 0..1 + rng.below(4) {
        let len = out.len();
        match rng.below(7) {
            0 if len > 0 => {
                let i = rng.below(len);
                out[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                out[i] = rng.next_u64() as u8;
            }
            2 => {
                let i = rng.below(len + 1);
                let n = 1 + rng.below(16);
                out.splice(i..i, (0..n).map(|_| rng.next_u64() as u8));
            }
            3 if len > 0 => {
                let i = rng.below(len);
                let n = (1 + rng.below(64)).min(len - i);
                out.drain(i..i + n);
            }
            4 if len > 0 => {
                // A chunk of this or another seed, copied in.
                let other = &seeds[rng.below(seeds.len())];
                if !other.is_empty() {
                    let a = rng.below(other.len());
                    let n = (1 + rng.below(256)).min(other.len() - a);
                    let at = rng.below(len + 1);
                    out.splice(at..at, other[a..a + n].iter().copied());
                }
            }
            5 if len >= 8 => {
                let i = rng.below(len - 7);
                let v = EXTREMES[rng.below(EXTREMES.len())];
                let width = [1, 2, 4, 8][rng.below(4)];
                out[i..i + width].copy_from_slice(&v.to_le_bytes()[..width]);
            }
            6 if len > 0 => out.truncate(rng.below(len)),
            _ => {}
        }
    }
    out
}

/// What a run found.
#[derive(Debug, Default)]
pub struct Findings {
    /// Inputs read.
    pub inputs: u64,
    /// Inputs that panicked, with the panic message.
    pub panics: Vec<(Vec<u8>, String)>,
    /// Inputs slower than [`SLOW`], with their time.
    pub slow: Vec<(Vec<u8>, Duration)>,
    /// The slowest input's time.
    pub slowest: Duration,
}

/// Reads `inputs` mutated inputs of `target` from `seed`, keeping what went wrong.
pub fn run(target: &Target, inputs: u64, seed: u64) -> Findings {
    let mut rng = Rng::new(seed);
    let mut found = Findings::default();
    if target.seeds.is_empty() {
        return found;
    }
    let quiet = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for _ in 0..inputs {
        let input = mutate(&target.seeds, &mut rng);
        let started = Instant::now();
        let outcome = std::panic::catch_unwind(|| (target.read)(&input));
        let took = started.elapsed();
        found.inputs += 1;
        found.slowest = found.slowest.max(took);
        if let Err(panic) = outcome {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            found.panics.push((input, message));
        } else if took > SLOW {
            found.slow.push((input, took));
        }
    }
    std::panic::set_hook(quiet);
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table targets start from files their readers accept, one of each writer.
    #[test]
    fn the_table_seeds_are_tables_their_readers_accept() {
        for target in targets() {
            let read: fn(&Path) -> bool = match target.name {
                "motion" => |p| data_schema::tables::motion::read(p).is_ok(),
                "fingering" => |p| data_schema::tables::fingering::read(p).is_ok(),
                _ => continue,
            };
            assert_eq!(target.seeds.len(), 2, "{}", target.name);
            assert_ne!(target.seeds[0], target.seeds[1]);
            for seed in &target.seeds {
                assert!(read(&input_file("seed.parquet", seed)), "{}", target.name);
            }
        }
    }

    /// The review target's seeds are files `apply` accepts, so mutations start from inputs
    /// that reach every row check rather than failing at the header.
    #[test]
    fn the_review_seeds_are_files_apply_accepts() {
        REVIEW.with(|review| {
            let options = review_options();
            let dir = tempfile::tempdir().unwrap();
            for (i, seed) in review.seeds.iter().enumerate() {
                let path = dir.path().join(format!("{i}.csv"));
                std::fs::write(&path, seed).unwrap();
                let report = annot::apply::check(&review.dataset, &review.lock, &path, &options)
                    .unwrap_or_else(|e| panic!("seed {i}: {e}"));
                assert_eq!(report.rows, 30, "seed {i}");
                if i > 0 {
                    assert!(report.changed > 0, "seed {i}: {report:?}");
                    assert!(
                        report.unsure > 0 && report.accepted > 0,
                        "seed {i}: {report:?}"
                    );
                }
            }
        });
    }
}
