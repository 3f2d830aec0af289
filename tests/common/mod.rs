//! A small but complete dataset, built through the library the way importers will build one,
//! and a runner for the `tipiano` binary.

use data_schema::PieceId;
use data_schema::dataset::{DataSource, Dataset, DatasetInfo};
use data_schema::mesh::PianoMesh;
use data_schema::tables::fingering::{self, NoteFingering};
use data_schema::tables::metadata::{self, Difficulty, Period, PieceMeta};
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::notes::{self, Note};
use data_schema::tables::splits::{self, Split};
use data_schema::units::FrameRate;
use data_schema::{Finger, FingeringCode, Hand, Joint, Key};
use glam::Vec3;
use std::path::Path;
use std::process::{Command, Output};

/// A program of the environment variable `var` (else `default`) that `works` finds working,
/// or `None` after saying why the caller skips — unless `required` is set to `1`, as `.ci/run`
/// does, so that CI can never skip: then a missing program fails the test. `missing` says what
/// is wrong, `hint` how to mend it.
fn tool(
    var: &str,
    default: &str,
    required: &str,
    works: impl Fn(&str) -> bool,
    missing: impl Fn(&str) -> String,
    hint: &str,
) -> Option<String> {
    let program = std::env::var(var).unwrap_or_else(|_| default.into());
    if works(&program) {
        return Some(program);
    }
    let missing = missing(&program);
    let is_required = std::env::var(required).is_ok_and(|v| v == "1");
    assert!(!is_required, "{required}=1 but {missing}");
    eprintln!("skipped: {missing} ({hint}, or set {var})");
    None
}

/// Whether `program args…` runs and succeeds.
fn succeeds(program: &str, args: &[&str]) -> bool {
    Command::new(program)
        .args(args)
        .output()
        .is_ok_and(|o| o.status.success())
}

/// A Python interpreter that can import every module of `modules`: `$TIPIANO_PYTHON`, else
/// `python3`. `None` (the caller skips, saying so) when it cannot — unless
/// `TIPIANO_REQUIRE_PYTHON=1`, which `.ci/run` sets so that CI can never skip these tests.
pub fn python_with(modules: &[&str]) -> Option<String> {
    let imports = format!("import {}", modules.join(", "));
    tool(
        "TIPIANO_PYTHON",
        "python3",
        "TIPIANO_REQUIRE_PYTHON",
        |python| succeeds(python, &["-c", &imports]),
        |python| format!("`{python}` cannot `{imports}`"),
        &format!("pip install {}", modules.join(" ")),
    )
}

/// A spreadsheet program that converts files headless: `$TIPIANO_SOFFICE`, else LibreOffice's
/// `soffice`. `None` (the caller skips, saying so) when there is none — unless
/// `TIPIANO_REQUIRE_SOFFICE=1`, which `.ci/run` sets (it installs LibreOffice).
pub fn spreadsheet() -> Option<String> {
    tool(
        "TIPIANO_SOFFICE",
        "soffice",
        "TIPIANO_REQUIRE_SOFFICE",
        |soffice| succeeds(soffice, &["--version"]),
        |soffice| format!("`{soffice}` does not run"),
        "apt install libreoffice-calc-nogui",
    )
}

/// Node.js with the packages of `scene/js/` installed (`npm ci` there): `$TIPIANO_NODE`, else
/// `node`. `None` (the caller skips, saying so) when either is missing — unless
/// `TIPIANO_REQUIRE_NODE=1`, which `.ci/run` sets (it runs `npm ci`).
pub fn node_with(package: &str) -> Option<String> {
    let installed = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scene/js/node_modules")
        .join(package);
    tool(
        "TIPIANO_NODE",
        "node",
        "TIPIANO_REQUIRE_NODE",
        |node| succeeds(node, &["--version"]) && installed.exists(),
        |node| {
            format!(
                "`{node}` does not run, or {} is not installed",
                installed.display()
            )
        },
        "install Node.js, then `npm ci` in scene/js",
    )
}

/// A headless Chromium: `$TIPIANO_CHROMIUM`, else Debian's `chromium`. `None` (the caller
/// skips, saying so) when there is none — unless `TIPIANO_REQUIRE_CHROMIUM=1`, which `.ci/run`
/// sets (it installs the package).
pub fn chromium() -> Option<String> {
    tool(
        "TIPIANO_CHROMIUM",
        "chromium",
        "TIPIANO_REQUIRE_CHROMIUM",
        |chromium| succeeds(chromium, &["--version"]),
        |chromium| format!("`{chromium}` does not run"),
        "apt install chromium",
    )
}

/// The simulated performance of the real Mozart K.265 (`mozart_k265_var1_hands.mid`, two
/// tracks), corpus seed 2, as a dataset in `dir/sim`: captured motion, truth, notes, meshes.
pub fn mozart_corpus(dir: &Path) -> std::path::PathBuf {
    let root = dir.join("sim");
    let midi = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/performances/mozart_k265_var1_hands.mid");
    let r = root.to_str().unwrap();
    let generate = tipiano(&[
        "corpus",
        "generate",
        "--out",
        r,
        "--seed",
        "2",
        "--midi",
        midi.to_str().unwrap(),
    ]);
    assert!(generate.status.success(), "{}", stderr(&generate));
    root
}

/// The staging folders (`.tipiano-…`) left in `dir`: none after a run that finished or failed.
pub fn staging_left_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tipiano-"))
        .collect()
}

/// Runs the binary with `args`.
pub fn tipiano(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tipiano"))
        .args(args)
        .output()
        .expect("the tipiano binary runs")
}

/// Standard output of a run, as text.
pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Standard error of a run, as text.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Two pieces of two seconds, a C-major run in the right hand over a held low C in the left,
/// with motion, truth, fingering, splits and the standard piano: every table of the layout.
pub fn write_tiny_dataset(dir: &Path) -> Dataset {
    let fps = FrameRate::FURELISE;
    let mut info = DatasetInfo::new("tiny", fps, DataSource::Simulated);
    info.provenance
        .insert("made_by".into(), "tests/common.rs".into());
    let dataset = Dataset::create(dir, info).unwrap();
    let duration = 2.0;
    let n_frames = fps.frames_in(duration);
    let ids = ["p1", "p2"].map(|p| PieceId::new(p).unwrap());
    let pieces: Vec<PieceMeta> = ids
        .iter()
        .map(|id| PieceMeta {
            piece_id: id.clone(),
            title: format!("Study {id}"),
            composer: "Czerny".into(),
            period: Period::Romantic,
            difficulty: Difficulty::new(4).unwrap(),
            pianist_id: "pianist-01".into(),
            duration_s: duration,
            n_frames,
        })
        .collect();
    metadata::write(&dataset.metadata_path(), &pieces).unwrap();
    let mut all_notes = Vec::new();
    let mut all_fingering = Vec::new();
    for id in &ids {
        let mut push = |key: &str, onset: f64, offset: f64, hand: Hand, finger: Finger| {
            let note_id = all_notes
                .iter()
                .filter(|n: &&Note| n.piece_id == *id)
                .count() as u32;
            all_notes.push(Note {
                piece_id: id.clone(),
                note_id,
                onset_s: onset,
                offset_s: offset,
                key: key.parse::<Key>().unwrap(),
                velocity: 70,
                hand: Some(hand),
            });
            all_fingering.push(NoteFingering::truth(
                id.clone(),
                note_id,
                FingeringCode::of(hand, finger),
            ));
        };
        push("C3", 0.0, 1.9, Hand::Left, Finger::Pinky);
        for (i, (key, finger)) in [
            ("C4", Finger::Thumb),
            ("D4", Finger::Index),
            ("E4", Finger::Middle),
        ]
        .into_iter()
        .enumerate()
        {
            push(
                key,
                0.5 * i as f64,
                0.5 * i as f64 + 0.45,
                Hand::Right,
                finger,
            );
        }
    }
    notes::write(&dataset.notes_path(), &all_notes).unwrap();
    fingering::write(&dataset.fingering_path(), &all_fingering).unwrap();
    splits::write(
        &dataset.splits_path(),
        &[
            (ids[0].clone(), Split::Train),
            (ids[1].clone(), Split::Test),
        ],
    )
    .unwrap();
    for id in &ids {
        let joints: Vec<Joint> = Joint::all().collect();
        let hand_at = |y: f32| {
            (0..n_frames as usize)
                .flat_map(|f| {
                    joints.iter().map(move |j| {
                        Vec3::new(0.1, y + j.index() as f32 * 0.002, 0.02 + f as f32 * 1e-5)
                    })
                })
                .collect::<Vec<_>>()
        };
        let m = Motion::new(joints.clone(), hand_at(0.3), hand_at(0.55)).unwrap();
        motion::write(&dataset.motion_path(id), &m).unwrap();
        motion::write(&dataset.truth_path(id), &m).unwrap();
    }
    PianoMesh::standard()
        .write_dir(&dataset.piano_dir())
        .unwrap();
    dataset
}

/// Every file below `root`, as paths relative to it, sorted.
pub fn files_under(root: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path)
            } else {
                out.push(path.strip_prefix(root).unwrap().to_path_buf())
            }
        }
    }
    out.sort();
    out
}

/// Runs the repository's Python script `script` (a path relative to the repository root) with
/// `args` under `python`; panics with its output unless it succeeds; returns its stdout.
pub fn run_python(python: &str, script: &str, args: &[&std::ffi::OsStr]) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(script);
    let out = Command::new(python)
        .arg(&path)
        .args(args)
        .output()
        .expect("the Python interpreter runs");
    assert!(
        out.status.success(),
        "{script} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts that a run exited with `code` and that its standard error holds every one of
/// `expected`, showing the whole message when not.
pub fn assert_fails(out: &Output, code: i32, expected: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "{err}");
    for e in expected {
        assert!(err.contains(e), "`{e}` not in:\n{err}");
    }
}

/// Writes `ok` (accept the proposal) into every blank `finger` cell of the review file
/// `queue`, as a reviewer who checked every row and agreed does: a blank cell records nothing.
pub fn accept_blank_rows(queue: &Path) {
    let mut reader = csv::Reader::from_path(queue).unwrap();
    let header = reader.headers().unwrap().clone();
    let finger = header.iter().position(|h| h == "finger").unwrap();
    let rows: Vec<Vec<String>> = reader
        .records()
        .map(|r| {
            let mut row: Vec<String> = r.unwrap().iter().map(str::to_string).collect();
            if row[finger].trim().is_empty() {
                row[finger] = "ok".into();
            }
            row
        })
        .collect();
    let mut writer = csv::Writer::from_path(queue).unwrap();
    writer.write_record(&header).unwrap();
    for row in rows {
        writer.write_record(&row).unwrap();
    }
    writer.flush().unwrap();
}

/// A copy of `from` at `to`, to change one file of a fixture.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// A note of a MIDI file [`midi`] writes: onset and length in ticks (480 a quarter at the
/// default 120 bpm, so 960 ticks a second), pitch, velocity, channel.
#[derive(Clone, Copy)]
pub struct N {
    pub at: u32,
    pub len: u32,
    pub pitch: u8,
    pub channel: u8,
}

pub const fn n(at: u32, len: u32, pitch: u8) -> N {
    N {
        at,
        len,
        pitch,
        channel: 0,
    }
}

/// A standard MIDI file of format 1, 480 ticks a quarter, one track per `(name, notes)` (a name
/// of `""` writes none).
pub fn midi(tracks: &[(&str, Vec<N>)]) -> Vec<u8> {
    fn vlq(mut v: u32, out: &mut Vec<u8>) {
        let mut bytes = vec![(v & 0x7f) as u8];
        v >>= 7;
        while v > 0 {
            bytes.push((v & 0x7f) as u8 | 0x80);
            v >>= 7;
        }
        out.extend(bytes.iter().rev());
    }
    let mut file = b"MThd\0\0\0\x06\0\x01".to_vec();
    file.extend((tracks.len() as u16).to_be_bytes());
    file.extend(480u16.to_be_bytes());
    for (name, notes) in tracks {
        // (tick, order, bytes): at one tick, releases before strikes, except a note of no
        // length, whose release follows its own strike.
        let mut events: Vec<(u32, u8, [u8; 3])> = Vec::new();
        for note in notes {
            let release = if note.len == 0 { 2 } else { 0 };
            events.push((note.at, 1, [0x90 | note.channel, note.pitch, 80]));
            events.push((
                note.at + note.len,
                release,
                [0x80 | note.channel, note.pitch, 0],
            ));
        }
        events.sort_by_key(|e| (e.0, e.1));
        let mut track = Vec::new();
        if !name.is_empty() {
            track.extend([0, 0xff, 0x03, name.len() as u8]);
            track.extend(name.as_bytes());
        }
        let mut last = 0;
        for (tick, _, bytes) in events {
            vlq(tick - last, &mut track);
            track.extend(bytes);
            last = tick;
        }
        track.extend([0, 0xff, 0x2f, 0]);
        file.extend(b"MTrk");
        file.extend((track.len() as u32).to_be_bytes());
        file.extend(track);
    }
    file
}
