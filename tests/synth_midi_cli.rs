//! `tipiano synth --midi`: a MIDI file alone to a one-piece dataset with whole hands, on the
//! three real performances; the notes checked against mido's reading of the same files, the
//! motion's key contact against `metrics f1`, fingering files matched note for note and refused
//! where they do not fit the performance.

use crate::common::{
    assert_fails, midi, n, python_with, run_python, staging_left_in, stderr, tipiano,
};
use data_schema::Joint;
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::{self, Source};
use data_schema::tables::{motion, notes};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn performance(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/performances")
        .join(file)
}

/// `tipiano synth --midi FILE --out OUT --json extra…`, which must succeed: its report.
fn synth_midi(file: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["synth", "--midi", file.to_str().unwrap()];
    args.extend(["--out", out.to_str().unwrap(), "--json"]);
    args.extend(extra);
    let run = tipiano(&args);
    assert!(run.status.success(), "{args:?}: {}", stderr(&run));
    serde_json::from_slice(&run.stdout).expect("JSON on stdout")
}

/// `(onset in ms, pitch)` → fingering code, for one dataset's one piece.
fn codes_by_note(root: &Path) -> HashMap<(i64, u8), u8> {
    let dataset = Dataset::open(root).unwrap();
    let all = notes::read(&dataset.notes_path()).unwrap();
    let rows = fingering::read(&dataset.fingering_path()).unwrap();
    let code: HashMap<u32, u8> = rows.iter().map(|r| (r.note_id, r.code.get())).collect();
    all.iter()
        .map(|n| {
            let at = ((n.onset_s * 1000.0).round() as i64, n.key.midi());
            (at, code[&n.note_id])
        })
        .collect()
}

/// Pairs of notes of different keys held at once (the first released more than 20 ms after the
/// second's strike) under the same finger of the same hand.
fn one_finger_on_two_keys(root: &Path) -> u64 {
    let codes = codes_by_note(root);
    let dataset = Dataset::open(root).unwrap();
    let all = notes::read(&dataset.notes_path()).unwrap();
    let code = |n: &notes::Note| codes[&((n.onset_s * 1000.0).round() as i64, n.key.midi())];
    let mut pairs = 0;
    for a in &all {
        for b in &all {
            let overlap = a.onset_s < b.onset_s && b.onset_s < a.offset_s - 0.02;
            pairs += u64::from(overlap && a.key != b.key && code(a) == code(b));
        }
    }
    pairs
}

#[test]
fn three_real_performances_become_datasets_with_whole_hands() {
    let python = python_with(&["mido", "pyarrow"]);
    let dir = tempfile::tempdir().unwrap();
    for (file, hands_named) in [
        ("mozart_k265_var1_raw.mid", false),
        ("mozart_k265_var1_hands.mid", true),
        ("fuer_elise_hands.mid", true),
    ] {
        let midi = performance(file);
        let out = dir.path().join(file);
        let report = synth_midi(&midi, &out, &[]);
        let piece = report["piece"].as_str().unwrap().to_string();
        let notes = report["import"]["notes"].as_u64().unwrap();
        // Hands from the track names where the file has them, else every note assigned.
        let (named, assigned) = (&report["hands"]["track_names"], &report["hands"]["none"]);
        if hands_named {
            assert_eq!(named.as_u64(), Some(notes), "{file}");
            assert_eq!(report["hands_from"]["from"], "track_names");
        } else {
            assert_eq!(assigned.as_u64(), Some(notes), "{file}");
            assert_eq!(report["hands_from"]["from"], "unknown");
        }
        // Every note's hand is in `notes.hand` now, whichever way it came.
        let written = notes::read(&Dataset::open(&out).unwrap().notes_path()).unwrap();
        assert!(written.iter().all(|n| n.hand.is_some()), "{file}");
        // The dataset is whole and every other command reads it.
        let check = tipiano(&["dataset", "check", out.to_str().unwrap()]);
        assert!(check.status.success(), "{file}: {}", stderr(&check));
        // Every note of the file, as an independent reader reads it.
        if let Some(python) = &python {
            let checked = run_python(
                python,
                "tests/notes_with_mido.py",
                &[midi.as_os_str(), out.as_os_str(), piece.as_ref()],
            );
            assert_eq!(checked.trim(), notes.to_string(), "{file}");
        }
        // The planner's fingering for every note, marked as such, and playable.
        let dataset = Dataset::open(&out).unwrap();
        let rows = fingering::read(&dataset.fingering_path()).unwrap();
        assert_eq!(rows.len() as u64, notes);
        assert!(rows.iter().all(|r| r.source == Source::Auto));
        assert_eq!(report["fingering"], "auto");
        // Its playability as reported: every pair of different keys one finger holds at
        // once (released more than 20 ms after the other's strike), counted here from the
        // written tables; none in any of the three.
        let playable = &report["playability"];
        assert_eq!(playable["notes"].as_u64(), Some(notes));
        let on_two_keys = one_finger_on_two_keys(&out);
        assert_eq!(playable["finger_on_two_keys"], on_two_keys, "{file}");
        assert_eq!(on_two_keys, 0, "{file}");
        // Whole hands for the whole piece, on the networks' default hand (no capture).
        let meta = &dataset.pieces(None).unwrap()[0];
        let motion =
            motion::read(&dataset.root().join(format!("synthesized/{piece}.parquet"))).unwrap();
        assert!(motion.joints().iter().copied().eq(Joint::all()));
        assert_eq!(motion.n_frames(), meta.n_frames as usize);
        assert!(
            !dataset.root().join("motion").exists(),
            "no capture claimed"
        );
        // The report names the files where they are now, not where they were staged.
        for (field, expected) in [("out", "synthesized"), ("prior", "prior.parquet")] {
            let named = PathBuf::from(report["synth"][field].as_str().unwrap());
            assert_eq!(named, out.join(expected));
            assert!(named.exists(), "{}", named.display());
        }
        assert_eq!(report["synth"]["pose"]["bones_default"], 1);
        // Its key contact, as `metrics f1` scores the written motion: the table's last row.
        let rows = report["synth"]["rows"].as_array().unwrap();
        let last = rows.last().unwrap();
        assert_eq!(last["method"], "Stage 4.4");
        let f1 = tipiano(&[
            "metrics",
            "f1",
            "--dataset",
            out.to_str().unwrap(),
            "--motion",
            "synthesized",
            "--json",
        ]);
        assert!(f1.status.success(), "{}", stderr(&f1));
        let f1: serde_json::Value = serde_json::from_slice(&f1.stdout).unwrap();
        let scored = f1["summary"]["both"]["f1"].as_f64().unwrap();
        assert_eq!(scored, last["f1"]["f1"].as_f64().unwrap(), "{file}: {f1}");
        assert!(scored > 0.95, "{file}: key contact F1 {scored}");
        // The hands stay hands on real music: no bone beyond ±5 %, no joint faster than
        // 5 m/s, no fingertip inside a key, no hand through the other.
        let v = &report["synth"]["validity"];
        for hand in v["hands"].as_array().unwrap() {
            for field in ["bone_frames", "speed_frames", "key_frames"] {
                assert_eq!(hand[field], 0, "{file}: {field}: {hand}");
            }
        }
        assert_eq!(v["hands_through_frames"], 0, "{file}");
    }
}

#[test]
fn a_fingering_file_fingers_the_notes_it_matches_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    // The two-track Mozart's planned fingering, as a PIG file, fingers the one-track file of
    // the same performance (every onset and key the same) note for note.
    let hands = dir.path().join("hands");
    synth_midi(
        &performance("mozart_k265_var1_hands.mid"),
        &hands,
        &["--stage", "1"],
    );
    let pig = dir.path().join("planned.pig");
    let export = tipiano(&[
        "export",
        "pig",
        "--dataset",
        hands.to_str().unwrap(),
        "--piece",
        "mozart_k265_var1_hands",
        "--out",
        pig.to_str().unwrap(),
    ]);
    assert!(export.status.success(), "{}", stderr(&export));
    let raw = dir.path().join("raw");
    let report = synth_midi(
        &performance("mozart_k265_var1_raw.mid"),
        &raw,
        &["--stage", "1", "--fingering", pig.to_str().unwrap()],
    );
    assert_eq!(report["fingering"], pig.display().to_string());
    assert_eq!(codes_by_note(&raw), codes_by_note(&hands));
    let rows = fingering::read(&Dataset::open(&raw).unwrap().fingering_path()).unwrap();
    assert!(rows.iter().all(|r| r.source == Source::Truth));

    // A CSV with a finger that does not exist: its line and field, and no dataset.
    let csv = dir.path().join("eleven.csv");
    std::fs::write(&csv, "onset_s,pitch,finger\n0.5,60,3\n0.7,62,11\n").unwrap();
    let bad = dir.path().join("bad");
    let midi = performance("mozart_k265_var1_raw.mid");
    let args = |fingering: &Path| {
        tipiano(&[
            "synth",
            "--midi",
            midi.to_str().unwrap(),
            "--fingering",
            fingering.to_str().unwrap(),
            "--out",
            bad.to_str().unwrap(),
        ])
    };
    assert_fails(&args(&csv), 1, &["eleven.csv", "line 3", "finger", "11"]);
    assert!(!bad.exists());
    // A well-formed CSV of other notes: the first note it does not finger, and no dataset.
    std::fs::write(&csv, "onset_s,pitch,finger\n0.5,60,3\n").unwrap();
    assert_fails(&args(&csv), 1, &["eleven.csv", "has no finger for the"]);
    assert!(!bad.exists());
    let left = staging_left_in(dir.path());
    assert!(left.is_empty(), "{left:?}");
    // A dataset is never written over.
    let again = tipiano(&[
        "synth",
        "--midi",
        midi.to_str().unwrap(),
        "--out",
        raw.to_str().unwrap(),
    ]);
    assert_fails(&again, 1, &["not empty"]);
    assert_eq!(codes_by_note(&raw), codes_by_note(&hands));
}

#[test]
fn a_score_of_two_unnamed_tracks_gets_its_hands_from_them() {
    // Notation software's export: two unnamed tracks, the upper staff first (425 notes), the
    // lower second (385), as mido counts them (tests/fixtures/NOTICE.md).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bach");
    let midi = performance("bach_midi_score.mid");
    let report = synth_midi(&midi, &out, &["--stage", "1"]);
    assert_eq!(report["hands_from"]["from"], "register", "{report}");
    assert_eq!(report["hands_from"]["lower_track"], 1);
    assert_eq!(report["hands_from"]["upper_track"], 0);
    assert_eq!(report["hands_from"]["crossed"], 0);
    assert_eq!(report["hands"]["register"], 810);
    assert_eq!(report["hands"]["none"], 0);
    let written = notes::read(&Dataset::open(&out).unwrap().notes_path()).unwrap();
    let count = |hand| written.iter().filter(|n| n.hand == Some(hand)).count();
    assert_eq!(count(data_schema::Hand::Right), 425);
    assert_eq!(count(data_schema::Hand::Left), 385);
    // The summary says which way the hands came.
    let table = tipiano(&[
        "synth",
        "--midi",
        midi.to_str().unwrap(),
        "--stage",
        "1",
        "--out",
        dir.path().join("table").to_str().unwrap(),
    ]);
    assert!(table.status.success(), "{}", stderr(&table));
    let said = crate::common::stdout(&table);
    assert!(
        said.contains("810 from the file's two unnamed tracks")
            && said.contains("track 1 the left"),
        "{said}"
    );
    // `import midi` reads them the same way.
    let imported = dir.path().join("imported");
    let import = tipiano(&[
        "import",
        "midi",
        "--out",
        imported.to_str().unwrap(),
        "--period",
        "Baroque",
        "--difficulty",
        "4",
        midi.to_str().unwrap(),
    ]);
    assert!(import.status.success(), "{}", stderr(&import));
    assert!(
        crate::common::stdout(&import)
            .contains("810 from two unnamed tracks that keep to their registers")
    );
    let notes = notes::read(&Dataset::open(&imported).unwrap().notes_path()).unwrap();
    assert!(notes.iter().all(|n| n.hand.is_some()));
}

/// C4 and C6 held together by the right hand's thumb and little finger, as a fingering file
/// says (used as given, never re-fingered): no hand spans two octaves (330 mm). The report
/// says what gave, and when: the fingertips pulled back from their keys during the chord; the
/// motion written breaks no check of `metrics validity`, which names the chord as the pair
/// held beyond its fingers' span, at its onset.
#[test]
fn an_impossible_stretch_is_repaired_when_it_happens_and_the_motion_stays_a_hand() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("stretch.mid");
    // 960 ticks a second: four notes a quarter of a second apart, the chord at 2 s for 1 s,
    // one more note at 3.5 s.
    let right = vec![
        n(0, 220, 72),
        n(240, 220, 74),
        n(480, 220, 76),
        n(720, 220, 77),
        n(1920, 960, 60),
        n(1920, 960, 84),
        n(3360, 220, 76),
    ];
    let left = vec![
        n(0, 220, 48),
        n(240, 220, 50),
        n(480, 220, 52),
        n(3360, 220, 48),
    ];
    std::fs::write(&file, midi(&[("Right Hand", right), ("Left Hand", left)])).unwrap();
    let csv = dir.path().join("fingers.csv");
    let rows = [
        (0.0, 72, 6),
        (0.25, 74, 7),
        (0.5, 76, 8),
        (0.75, 77, 9),
        (2.0, 60, 6),
        (2.0, 84, 10),
        (3.5, 76, 8),
        (0.0, 48, 5),
        (0.25, 50, 4),
        (0.5, 52, 3),
        (3.5, 48, 5),
    ];
    let mut text = String::from("onset_s,pitch,finger\n");
    for (t, pitch, finger) in rows {
        text.push_str(&format!("{t},{pitch},{finger}\n"));
    }
    std::fs::write(&csv, text).unwrap();
    let out = dir.path().join("out");
    let report = synth_midi(&file, &out, &["--fingering", csv.to_str().unwrap()]);
    let rows = report["synth"]["rows"].as_array().unwrap();
    assert_eq!(rows.last().unwrap()["method"], "Stage 4.4");
    let repairs = &report["synth"]["pose"]["repairs"];
    assert_eq!(repairs.as_array().unwrap().len(), 1, "{repairs}");
    let right = &repairs[0]["hands"][1];
    assert!(
        right["pressing_tips_pulled"].as_u64().unwrap() > 0,
        "{right}"
    );
    // Every tip pulled back is pulled during the chord, while the hand holds it.
    let pulled = right["tips_pulled"]["worst"].as_array().unwrap();
    assert!(!pulled.is_empty());
    for m in pulled {
        let t = m["time_s"].as_f64().unwrap();
        assert!((2.0..3.1).contains(&t), "{m}");
        assert!(m["what"].as_str().unwrap().contains("pressing"), "{m}");
    }
    // The motion written breaks no check of `metrics validity`; the fingering's impossible
    // pair is named, when it is asked for.
    let check = tipiano(&[
        "metrics",
        "validity",
        "--dataset",
        out.to_str().unwrap(),
        "--motion",
        "synthesized",
        "--json",
    ]);
    assert!(check.status.success(), "{}", stderr(&check));
    let v: serde_json::Value = serde_json::from_slice(&check.stdout).unwrap();
    for (h, hand) in v["hands"].as_array().unwrap().iter().enumerate() {
        assert_eq!(hand["bones_from_networks"], 1, "{hand}");
        for field in ["bone_frames", "speed_frames", "key_frames", "limit_frames"] {
            assert_eq!(hand[field], 0, "{field}: {hand}");
        }
        for field in ["bones_left", "speed_left", "limits_left"] {
            assert_eq!(repairs[0]["hands"][h][field], 0, "{field}: {repairs}");
        }
    }
    assert_eq!(v["hands_through_frames"], 0, "{v}");
    assert_eq!(v["hands"][0]["reach_pairs"], 0, "{v}");
    assert_eq!(v["hands"][1]["reach_pairs"], 1, "{v}");
    let pair = &v["pieces"][0]["hands"][1]["reach"]["worst"][0];
    assert_eq!(pair["what"], "C4 (1) and C6 (5)", "{pair}");
    // Two octaves against the thumb and little finger's practical 15 semitones.
    assert_eq!(pair["value"], 9.0, "{pair}");
    assert!(
        (pair["time_s"].as_f64().unwrap() - 2.0).abs() < 1e-3,
        "{pair}"
    );
    // Drawn over time, one piece: no --piece needed.
    let svg = dir.path().join("validity.svg");
    let drawn = tipiano(&[
        "metrics",
        "validity",
        "--dataset",
        out.to_str().unwrap(),
        "--motion",
        "synthesized",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(drawn.status.success(), "{}", stderr(&drawn));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    assert!(text.contains("right hand: the fastest joint, m/s — 0 frames beyond 5"));
    // The picture is never drawn over a file that exists without --force, nor for a piece the
    // dataset does not have; either way the file is as it was.
    let again = |extra: &[&str]| {
        let mut args = vec![
            "metrics",
            "validity",
            "--dataset",
            out.to_str().unwrap(),
            "--motion",
            "synthesized",
            "--svg",
            svg.to_str().unwrap(),
        ];
        args.extend(extra);
        tipiano(&args)
    };
    std::fs::write(&svg, "mine").unwrap();
    let refused = again(&[]);
    assert!(!refused.status.success());
    assert!(stderr(&refused).contains("--force"), "{}", stderr(&refused));
    let unknown = again(&["--piece", "nope", "--force"]);
    assert!(!unknown.status.success());
    assert!(
        stderr(&unknown).contains("--piece nope: no such piece"),
        "{}",
        stderr(&unknown)
    );
    assert_eq!(std::fs::read_to_string(&svg).unwrap(), "mine");
    // Pose errors need a reference a dataset from MIDI alone does not have: the error says
    // so and names the command that needs none.
    let pose = tipiano(&[
        "metrics",
        "pose",
        "--dataset",
        out.to_str().unwrap(),
        "--motion",
        "synthesized",
    ]);
    assert!(!pose.status.success());
    let message = stderr(&pose);
    assert!(
        message.contains("neither a true nor a captured motion")
            && message.contains("metrics validity"),
        "{message}"
    );
    // synth's own report carries the same figures.
    assert_eq!(report["synth"]["validity"]["hands"], v["hands"]);
}
