//! `tipiano import midi|pig` and `corpus generate --midi` on real files
//! (`tests/fixtures/`, see `tests/fixtures/NOTICE.md`).

use crate::common::{assert_fails, stderr, tipiano};
use data_schema::dataset::Dataset;
use data_schema::tables::{fingering, notes, pedal};
use data_schema::{Finger, FingeringCode, Hand};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn import(kind: &str, files: &[PathBuf], out: &Path) -> std::process::Output {
    let mut args = vec!["import".to_string(), kind.into()];
    args.extend(files.iter().map(|f| f.display().to_string()));
    args.extend(
        [
            "--out",
            out.to_str().unwrap(),
            "--period",
            "classical",
            "--difficulty",
            "5",
        ]
        .map(String::from),
    );
    tipiano(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn real_midi_performances_import_with_hands_tempo_and_pedal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("midi");
    let files = [
        "fuer_elise_hands.mid",
        "mozart_k265_var1_raw.mid",
        "mozart_k265_var1_hands.mid",
    ]
    .map(|f| fixture(&format!("performances/{f}")));
    let run = import("midi", &files, &out);
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(
        tipiano(&["dataset", "check", out.to_str().unwrap()])
            .status
            .success()
    );
    let dataset = Dataset::open(&out).unwrap();
    let all = notes::read(&dataset.notes_path()).unwrap();
    let of = |piece: &str| {
        all.iter()
            .filter(|n| n.piece_id.as_str() == piece)
            .collect::<Vec<_>>()
    };
    // The counts the files' notice gives: Für Elise 1040 notes, 605 right and 435 left, ~156 s.
    let elise = of("fuer_elise_hands");
    assert_eq!(elise.len(), 1040);
    assert_eq!(
        elise.iter().filter(|n| n.hand == Some(Hand::Right)).count(),
        605
    );
    assert_eq!(
        elise.iter().filter(|n| n.hand == Some(Hand::Left)).count(),
        435
    );
    let end = elise.iter().map(|n| n.offset_s).fold(0.0, f64::max);
    assert!((150.0..160.0).contains(&end), "Für Elise ends at {end} s");
    // The raw Mozart file: one track without hand names, with sustain-pedal events.
    let raw = of("mozart_k265_var1_raw");
    assert_eq!(raw.len(), 219);
    assert!(raw.iter().all(|n| n.hand.is_none()));
    let events = pedal::read(&dataset.pedal_path()).unwrap();
    assert!(
        events
            .iter()
            .any(|e| e.piece_id.as_str() == "mozart_k265_var1_raw" && e.value >= 64)
    );
    assert!(
        events
            .iter()
            .all(|e| e.piece_id.as_str() == "mozart_k265_var1_raw"),
        "the hand-split files carry no pedal"
    );
    // The same performance, hand-split: the same notes at the same times.
    let hands = of("mozart_k265_var1_hands");
    assert_eq!(hands.len(), raw.len());
    assert!(
        (raw[0].onset_s - hands[0].onset_s).abs() < 0.01,
        "{} vs {}",
        raw[0].onset_s,
        hands[0].onset_s
    );
    assert_eq!(
        std::fs::read(dataset.midi_path(&raw[0].piece_id)).unwrap(),
        std::fs::read(&files[1]).unwrap()
    );
}

#[test]
fn a_truncated_midi_file_stops_the_import_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(fixture("performances/fuer_elise_hands.mid")).unwrap();
    let cut = dir.path().join("cut.mid");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = dir.path().join("out");
    let run = import(
        "midi",
        &[fixture("performances/mozart_k265_var1_raw.mid"), cut],
        &out,
    );
    assert_fails(&run, 1, &["cut.mid"]);
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no staging folder left behind"
    );
}

#[test]
fn pig_files_import_with_their_fingering_and_substitutions() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("sub.txt");
    std::fs::write(&sub, "//Version: PianoFingering_v170101\n0\t0.0\t1.0\tC4\t64\t80\t0\t4_1\n1\t0.5\t1.5\tBb2\t64\t80\t1\t-2\n").unwrap();
    let out = dir.path().join("pig");
    let run = import(
        "pig",
        &[fixture("beringer/scales_c_major_fingering.txt"), sub],
        &out,
    );
    assert!(run.status.success(), "{}", stderr(&run));
    let dataset = Dataset::open(&out).unwrap();
    let all = notes::read(&dataset.notes_path()).unwrap();
    let fingers = fingering::read(&dataset.fingering_path()).unwrap();
    assert_eq!(
        all.iter()
            .filter(|n| n.piece_id.as_str() == "scales_c_major_fingering")
            .count(),
        174
    );
    let first = fingers
        .iter()
        .find(|f| f.piece_id.as_str() == "sub" && f.note_id == 0)
        .unwrap();
    assert_eq!(first.code, FingeringCode::of(Hand::Right, Finger::Ring));
    assert_eq!(first.reason.as_deref(), Some("substitution:6"));
    let second = fingers
        .iter()
        .find(|f| f.piece_id.as_str() == "sub" && f.note_id == 1)
        .unwrap();
    assert_eq!(second.code, FingeringCode::of(Hand::Left, Finger::Index));

    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "0\t0.0\t1.0\tC4\t64\t80\t0\t7\n").unwrap();
    let run = import("pig", &[bad], &dir.path().join("never"));
    assert_fails(&run, 1, &["bad.txt", "line 1"]);
    assert!(!dir.path().join("never").exists());
}

#[test]
fn the_corpus_can_perform_real_midi() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let file = fixture("performances/mozart_k265_var1_hands.mid");
    let run = tipiano(&[
        "corpus",
        "generate",
        "--out",
        out.to_str().unwrap(),
        "--midi",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["summary"]["pieces"], 1);
    assert_eq!(v["summary"]["notes"], 219);
    let f1 = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        out.to_str().unwrap(),
        "--motion",
        "truth",
        "--json",
    ]);
    let f1: serde_json::Value = serde_json::from_slice(&f1.stdout).unwrap();
    assert!(f1["summary"]["both"]["f1"].as_f64().unwrap() > 0.95, "{f1}");
}

fn import_furelise(src: &Path, out: &Path) -> std::process::Output {
    tipiano(&[
        "import",
        "furelise",
        src.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--period",
        "Romantic",
        "--difficulty",
        "6",
        "--json",
    ])
}

#[test]
fn a_furelise_release_imports_joints_in_the_piano_frame_without_python() {
    // tests/fixtures/furelise/make_fixtures.py wrote these: float32 under pickle protocol 2 with
    // `verts`, float64 under protocol 4 with `vertices`; the right thumb presses C4 exactly while
    // each MIDI note sounds, so a wrong axis or shift would show at once in the F1.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fe");
    let run = import_furelise(&fixture("furelise/release"), &out);
    assert!(run.status.success(), "{}", stderr(&run));
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["summary"]["pieces"], 2);
    assert_eq!(v["summary"]["notes"], 4);
    assert!(
        tipiano(&["dataset", "check", out.to_str().unwrap()])
            .status
            .success()
    );
    let dataset = Dataset::open(&out).unwrap();
    let meta =
        data_schema::tables::metadata::read(&dataset.metadata_path(), dataset.info().fps).unwrap();
    assert_eq!(
        meta.iter()
            .map(|m| (
                m.piece_id.as_str(),
                m.n_frames,
                m.title.as_str(),
                m.pianist_id.as_str()
            ))
            .collect::<Vec<_>>(),
        vec![
            ("001", 100, "Fixture piece 1", "4"),
            ("002", 90, "Fixture piece 2", "5")
        ]
    );
    let f1 = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        out.to_str().unwrap(),
        "--json",
    ]);
    let f1: serde_json::Value = serde_json::from_slice(&f1.stdout).unwrap();
    assert_eq!(f1["summary"]["both"]["f1"].as_f64(), Some(1.0), "{f1}");
    assert!(
        f1["summary"]["left"].is_null(),
        "the MIDI has no hand tracks: per-hand scores are undefined"
    );
}

#[test]
fn a_pickle_without_joints_or_cut_short_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let run = import_furelise(&fixture("furelise/no_joints"), &dir.path().join("a"));
    assert_fails(&run, 1, &["motion.pkl", "left.joints", "no `joints`"]);
    assert!(!dir.path().join("a").exists());

    // A release whose second pickle is cut short.
    let src = dir.path().join("release");
    for piece in ["001", "002"] {
        let to = src.join("dataset").join(piece);
        std::fs::create_dir_all(&to).unwrap();
        for f in ["motion.pkl", "midi.mid", "metadata.json"] {
            std::fs::copy(
                fixture(&format!("furelise/release/dataset/{piece}/{f}")),
                to.join(f),
            )
            .unwrap();
        }
    }
    let pkl = src.join("dataset/002/motion.pkl");
    let bytes = std::fs::read(&pkl).unwrap();
    std::fs::write(&pkl, &bytes[..bytes.len() / 3]).unwrap();
    let run = import_furelise(&src, &dir.path().join("b"));
    assert_fails(&run, 1, &["002/motion.pkl", "ends early"]);
    assert!(!dir.path().join("b").exists());
}

#[test]
fn pig_export_gives_back_what_was_imported() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pig");
    let originals = [
        fixture("beringer/broken_chords_bflat_minor_fingering.txt"),
        fixture("beringer/scales_e_major_fingering.txt"),
    ];
    assert!(import("pig", &originals, &out).status.success());
    for original in &originals {
        let piece = original.file_stem().unwrap().to_str().unwrap();
        let exported = dir.path().join(format!("{piece}.txt"));
        let run = tipiano(&[
            "export",
            "pig",
            "--dataset",
            out.to_str().unwrap(),
            "--piece",
            piece,
            "--out",
            exported.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{}", stderr(&run));
        let key = |n: &import::pig::PigNote| (n.onset_s.to_bits(), n.key);
        let mut before = import::pig::read(original).unwrap();
        before.sort_by_key(key);
        let after = import::pig::read(&exported).unwrap();
        assert_eq!(before.len(), after.len());
        for (b, a) in before.iter().zip(&after) {
            assert_eq!(
                (
                    b.onset_s,
                    b.offset_s,
                    b.key,
                    b.onset_velocity,
                    b.hand,
                    b.finger
                ),
                (
                    a.onset_s,
                    a.offset_s,
                    a.key,
                    a.onset_velocity,
                    a.hand,
                    a.finger
                ),
                "{piece}"
            );
        }
    }
    let run = tipiano(&[
        "export",
        "pig",
        "--dataset",
        out.to_str().unwrap(),
        "--piece",
        "nope",
        "--out",
        dir.path().join("x.txt").to_str().unwrap(),
    ]);
    assert_fails(&run, 1, &["nope"]);
}
