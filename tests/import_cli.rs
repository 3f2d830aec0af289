//! `tipiano import midi|pig` and `corpus generate --midi` on real files
//! (`tests/fixtures/`, see `tests/fixtures/NOTICE.md`).

use crate::common::{assert_fails, copy_dir, stderr, tipiano};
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

/// A Standard MIDI File of `format` with `division` and the given track bodies.
fn smf(format: u16, division: u16, tracks: &[Vec<u8>]) -> Vec<u8> {
    let mut bytes = b"MThd\0\0\0\x06".to_vec();
    for v in [format, tracks.len() as u16, division] {
        bytes.extend(v.to_be_bytes());
    }
    for track in tracks {
        bytes.extend(b"MTrk");
        bytes.extend((track.len() as u32).to_be_bytes());
        bytes.extend(track);
    }
    bytes
}

/// A delta time as MIDI writes it (7 bits a byte, high bit set on all but the last).
fn delta(mut ticks: u32) -> Vec<u8> {
    let mut out = vec![(ticks & 0x7f) as u8];
    ticks >>= 7;
    while ticks > 0 {
        out.insert(0, (ticks & 0x7f) as u8 | 0x80);
        ticks >>= 7;
    }
    out
}

/// C4 for a quarter (480 ticks), then the end of the track, after `before`.
fn tune(before: &[u8]) -> Vec<u8> {
    let mut t = before.to_vec();
    t.extend([0x00, 0x90, 60, 80]);
    t.extend(delta(480));
    t.extend([0x80, 60, 0, 0x00, 0xff, 0x2f, 0x00]);
    t
}

#[test]
fn broken_midi_is_refused_by_every_command_that_reads_it_and_odd_notes_are_counted() {
    let dir = tempfile::tempdir().unwrap();
    let mut stray = vec![0x00, 0x90, 62, 80];
    stray.extend(delta(554_400 * 480)); // 77 hours at 120 bpm
    stray.extend([0x80, 62, 0]);
    let cases: [(&str, Vec<u8>, &str); 5] = [
        ("no_tracks", smf(1, 480, &[]), "no tracks"),
        (
            "format2",
            smf(2, 480, &[tune(&[]), tune(&[])]),
            "independent sequences",
        ),
        ("division0", smf(0, 0, &[tune(&[])]), "0 ticks"),
        (
            "tempo0",
            smf(0, 480, &[tune(&[0x00, 0xff, 0x51, 0x03, 0, 0, 0])]),
            "a tempo of 0",
        ),
        ("stray", smf(0, 480, &[tune(&stray)]), "77.0 hours in"),
    ];
    for (name, bytes, words) in cases {
        let file = dir.path().join(format!("{name}.mid"));
        std::fs::write(&file, bytes).unwrap();
        let out = dir.path().join(format!("{name}-import"));
        assert_fails(
            &import("midi", std::slice::from_ref(&file), &out),
            1,
            &[&format!("{name}.mid"), words],
        );
        assert!(!out.exists());
        let corpus = dir.path().join(format!("{name}-corpus"));
        let run = tipiano(&[
            "corpus",
            "generate",
            "--midi",
            file.to_str().unwrap(),
            "--out",
            corpus.to_str().unwrap(),
        ]);
        assert_fails(&run, 1, &[&format!("{name}.mid"), words]);
        assert!(!corpus.exists());
    }
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| !n.ends_with(".mid"))
        .collect();
    assert!(left.is_empty(), "{left:?}");

    // A note below the keyboard and one never released: imported without them, said with counts.
    let mut odd = vec![0x00, 0x90, 20, 80, 0x60, 0x80, 20, 0, 0x00, 0x90, 64, 80];
    odd.extend(tune(&[]));
    let file = dir.path().join("odd.mid");
    std::fs::write(&file, smf(0, 480, &[odd])).unwrap();
    let out = dir.path().join("odd");
    let run = tipiano(&[
        "import",
        "midi",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--period",
        "classical",
        "--difficulty",
        "5",
        "--json",
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(
        report["summary"]["skipped"]["outside_keyboard"], 1,
        "{report}"
    );
    assert_eq!(report["summary"]["skipped"]["unreleased"], 1, "{report}");
    let kept = notes::read(&Dataset::open(&out).unwrap().notes_path()).unwrap();
    let keys: Vec<u8> = kept.iter().map(|n| n.key.midi()).collect();
    assert_eq!(keys, [60, 64]);
    let corpus = dir.path().join("odd-corpus");
    let run = tipiano(&[
        "corpus",
        "generate",
        "--midi",
        file.to_str().unwrap(),
        "--out",
        corpus.to_str().unwrap(),
        "--json",
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(
        report["summary"]["skipped"]["outside_keyboard"], 1,
        "{report}"
    );
    assert_eq!(report["summary"]["skipped"]["unreleased"], 1, "{report}");
}

#[test]
fn broken_pig_files_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let header = "//Version: PianoFingering_v170101";
    let note = "0\t0.0\t0.5\tC4\t64\t80\t0\t1";
    for (name, text, words) in [
        ("empty", String::new(), "not a PIG file"),
        ("headless", format!("{note}\n"), "not the header"),
        ("no_notes", format!("{header}\n"), "without a note"),
        (
            "extra",
            format!("{header}\n{note}\t9\n"),
            "9 fields, expected 8",
        ),
        (
            "finger11",
            format!("{header}\n0\t0.0\t0.5\tC4\t64\t80\t0\t11\n"),
            "line 2",
        ),
    ] {
        let file = dir.path().join(format!("{name}_fingering.txt"));
        std::fs::write(&file, text).unwrap();
        let out = dir.path().join(format!("{name}-out"));
        assert_fails(
            &import("pig", &[file], &out),
            1,
            &[&format!("{name}_fingering.txt"), words],
        );
        assert!(!out.exists());
    }
    // A byte-order mark, as some editors save, is not a fault.
    let file = dir.path().join("bom_fingering.txt");
    std::fs::write(&file, format!("\u{feff}{header}\n{note}\n")).unwrap();
    let out = dir.path().join("bom-out");
    let run = import("pig", &[file], &out);
    assert!(run.status.success(), "{}", stderr(&run));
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
    // The true hands press what the MIDI sounds: hardly a false press; a frame or so of each
    // note's start and end missed, since the performer's tips cross the paper's thresholds at
    // the onset itself (its calibration) — many frames of the variation's fast notes.
    let both = &f1["summary"]["both"];
    assert!(both["precision"].as_f64().unwrap() > 0.99, "{f1}");
    assert!(both["f1"].as_f64().unwrap() > 0.9, "{f1}");
}

fn import_furelise(src: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "import",
        "furelise",
        src.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    if !extra.contains(&"--pieces-meta") {
        args.extend(["--period", "Romantic", "--difficulty", "6"]);
    }
    args.extend(extra);
    tipiano(&args)
}

fn f1_of(dataset: &Path) -> f64 {
    let f1 = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        dataset.to_str().unwrap(),
        "--json",
    ]);
    assert!(f1.status.success(), "{}", stderr(&f1));
    let f1: serde_json::Value = serde_json::from_slice(&f1.stdout).unwrap();
    f1["summary"]["both"]["f1"].as_f64().unwrap()
}

#[test]
fn a_furelise_release_as_published_imports_joints_as_stored() {
    // tests/fixtures/furelise/make_fixtures.py wrote the release as published: the top-level
    // list, `dataset/000/` with audio and a viewer's files beside the pickle, joints stored
    // Z-up and meshes Y-up, both 0.74 m above the floor; float32 under pickle protocol 2 with
    // `verts`, float64 under protocol 4 with `vertices`. The right thumb presses C4 exactly while
    // each MIDI note sounds, so a wrong axis or shift would show at once in the F1.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fe");
    let run = import_furelise(&fixture("furelise/release"), &out, &[]);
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
            ("000", 100, "Fixture piece 0", "3"),
            ("001", 90, "Fixture piece 1", "4")
        ]
    );
    // Joints as stored, moved down with the meshes: the pressing thumb 4 mm into C4, at the
    // key's centre line (the fixture's numbers, not the importer's).
    let motion = data_schema::tables::motion::read(
        &dataset.motion_path(&data_schema::PieceId::new("000").unwrap()),
    )
    .unwrap();
    let thumb = motion
        .position(Hand::Right, 20, data_schema::Joint::tip(Finger::Thumb))
        .unwrap();
    let c4_centre = 23.0 * 0.0235 + 0.01125;
    assert!((thumb.z + 0.004).abs() < 1e-5, "{thumb}");
    assert!(
        (thumb.y - c4_centre).abs() < 1e-5 && (thumb.x - 0.12).abs() < 1e-5,
        "{thumb}"
    );
    assert_eq!(f1_of(&out), 1.0);
    let f1 = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        out.to_str().unwrap(),
        "--json",
    ]);
    let f1: serde_json::Value = serde_json::from_slice(&f1.stdout).unwrap();
    assert!(
        f1["summary"]["left"].is_null(),
        "the MIDI has no hand tracks: per-hand scores are undefined"
    );

    // A subset, by the list's ids.
    let one = dir.path().join("one");
    let run = import_furelise(&fixture("furelise/release"), &one, &["--pieces", "1"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let dataset = Dataset::open(&one).unwrap();
    let meta =
        data_schema::tables::metadata::read(&dataset.metadata_path(), dataset.info().fps).unwrap();
    assert_eq!(meta.len(), 1);
    assert_eq!(meta[0].piece_id.as_str(), "001");
    let run = import_furelise(
        &fixture("furelise/release"),
        &dir.path().join("none"),
        &["--pieces", "0,12"],
    );
    assert_fails(&run, 1, &["no piece 012", "--pieces"]);
}

#[test]
fn joints_turned_like_the_meshes_are_refused_by_the_plausibility_check() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("release");
    copy_dir(&fixture("furelise/release"), &src);
    for piece in ["000", "001"] {
        std::fs::copy(
            fixture(&format!("furelise/turned/dataset/{piece}/motion.pkl")),
            src.join(format!("dataset/{piece}/motion.pkl")),
        )
        .unwrap();
    }
    let out = dir.path().join("fe");
    let run = import_furelise(&src, &out, &[]);
    assert_fails(
        &run,
        1,
        &[
            "000/motion.pkl",
            "from the sounding key on average",
            "0 % of 2 notes have a fingertip within 30 mm",
            "are the joints in another frame",
            "--skip-plausibility",
        ],
    );
    assert!(!out.exists(), "nothing is written");
    let run = import_furelise(&src, &out, &["--skip-plausibility"]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert_eq!(f1_of(&out), 0.0, "imported as asked, and it shows");
    let info = std::fs::read_to_string(out.join("dataset.json")).unwrap();
    assert!(info.contains("skipped (--skip-plausibility)"), "{info}");
}

#[test]
fn the_release_list_and_the_piece_folders_must_agree() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("release");
    copy_dir(&fixture("furelise/release"), &src);
    // A hidden folder is no piece.
    std::fs::create_dir_all(src.join("dataset/.ipynb_checkpoints")).unwrap();
    assert!(
        import_furelise(&src, &dir.path().join("hidden"), &[])
            .status
            .success()
    );
    copy_dir(&src.join("dataset/001"), &src.join("dataset/002"));
    let run = import_furelise(&src, &dir.path().join("a"), &[]);
    assert_fails(
        &run,
        1,
        &[
            "metadata.json",
            "lists no piece 002",
            "dataset/002 is there",
        ],
    );
    std::fs::remove_dir_all(src.join("dataset/002")).unwrap();
    std::fs::remove_dir_all(src.join("dataset/001")).unwrap();
    let run = import_furelise(&src, &dir.path().join("b"), &[]);
    assert_fails(
        &run,
        1,
        &[
            "metadata.json",
            "entry 1 lists piece 1",
            "dataset/001 is not there",
        ],
    );
    assert!(!dir.path().join("a").exists() && !dir.path().join("b").exists());
}

#[test]
fn period_and_difficulty_per_piece_from_a_csv_file() {
    let dir = tempfile::tempdir().unwrap();
    let meta_csv = dir.path().join("pieces.csv");
    std::fs::write(
        &meta_csv,
        "piece_id,period,difficulty\n000,Baroque,3\n001,Romantic,8\n",
    )
    .unwrap();
    let out = dir.path().join("fe");
    let run = import_furelise(
        &fixture("furelise/release"),
        &out,
        &["--pieces-meta", meta_csv.to_str().unwrap()],
    );
    assert!(run.status.success(), "{}", stderr(&run));
    let dataset = Dataset::open(&out).unwrap();
    let meta =
        data_schema::tables::metadata::read(&dataset.metadata_path(), dataset.info().fps).unwrap();
    assert_eq!(
        meta.iter()
            .map(|m| (m.period.to_string(), m.difficulty.level()))
            .collect::<Vec<_>>(),
        vec![("Baroque".to_string(), 3), ("Romantic".to_string(), 8)]
    );

    // Every piece needs a row; every row must be valid.
    let m = meta_csv.to_str().unwrap();
    for (rows, expected) in [
        (
            "000,Baroque,3\n",
            &["pieces.csv", "no row for piece 001"][..],
        ),
        (
            "000,Baroque,3\n001,Rococo,8\n",
            &["pieces.csv, line 3, field `period`", "`Rococo`"][..],
        ),
        (
            "000,Baroque,3\n001,Romantic,10\n",
            &["line 3, field `difficulty`", "10 is not a Henle level"][..],
        ),
        (
            "000,Baroque,3\n000,Romantic,4\n",
            &["line 3, field `piece_id`", "also on line 2"][..],
        ),
    ] {
        std::fs::write(&meta_csv, format!("piece_id,period,difficulty\n{rows}")).unwrap();
        let run = import_furelise(
            &fixture("furelise/release"),
            &dir.path().join("a"),
            &["--pieces-meta", m],
        );
        assert_fails(&run, 1, expected);
        assert!(!dir.path().join("a").exists());
    }

    // The same option for MIDI files, whose piece ids are their file names.
    std::fs::write(
        &meta_csv,
        "piece_id,period,difficulty\nfuer_elise_hands,Classical,4\n",
    )
    .unwrap();
    let midi_out = dir.path().join("midi");
    let elise = fixture("performances/fuer_elise_hands.mid");
    let elise = elise.to_str().unwrap();
    let midi = |out: &Path, meta: &[&str]| {
        let mut args = vec!["import", "midi", elise, "--out", out.to_str().unwrap()];
        args.extend(meta);
        tipiano(&args)
    };
    let run = midi(&midi_out, &["--pieces-meta", m]);
    assert!(run.status.success(), "{}", stderr(&run));
    let dataset = Dataset::open(&midi_out).unwrap();
    let meta =
        data_schema::tables::metadata::read(&dataset.metadata_path(), dataset.info().fps).unwrap();
    assert_eq!(meta[0].difficulty.level(), 4);
    // Either one value for all, or the file: not both, not neither.
    for meta in [
        &[][..],
        &[
            "--pieces-meta",
            m,
            "--period",
            "Classical",
            "--difficulty",
            "4",
        ],
    ] {
        let run = midi(&dir.path().join("b"), meta);
        assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
    }
}

#[test]
fn a_pickle_without_joints_or_cut_short_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    // An old-style release: no top-level list, a `metadata.json` in the piece folder.
    let run = import_furelise(&fixture("furelise/no_joints"), &dir.path().join("a"), &[]);
    assert_fails(&run, 1, &["motion.pkl", "left.joints", "no `joints`"]);
    assert!(!dir.path().join("a").exists());

    // A release whose second pickle is cut short.
    let src = dir.path().join("release");
    copy_dir(&fixture("furelise/release"), &src);
    let pkl = src.join("dataset/001/motion.pkl");
    let bytes = std::fs::read(&pkl).unwrap();
    std::fs::write(&pkl, &bytes[..bytes.len() / 3]).unwrap();
    let run = import_furelise(&src, &dir.path().join("b"), &[]);
    assert_fails(&run, 1, &["001/motion.pkl", "ends early"]);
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
