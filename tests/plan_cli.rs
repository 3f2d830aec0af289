//! `tipiano corpus plan`: the fingering planner against expert fingerings (Beringer's studies in
//! PIG format, `tests/fixtures/beringer/`, see `tests/fixtures/NOTICE.md`).

use crate::common::{stderr, stdout, tipiano};
use std::path::PathBuf;

fn beringer() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/beringer");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
}

#[test]
fn the_planner_agrees_with_beringer_about_as_often_as_published_models_agree_with_pig() {
    let files = beringer();
    assert_eq!(files.len(), 34);
    let mut args = vec![
        "corpus".to_string(),
        "plan".into(),
        "--json".into(),
        "--pig".into(),
    ];
    args.extend(files.iter().map(|f| f.display().to_string()));
    let out = tipiano(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["overall"]["notes"], 3276);
    let rate = v["overall"]["rate"].as_f64().unwrap();
    // 81.5 % measured, the same leave-one-file-out (fingering/README.md); published PIG models
    // reach 64–68 % on other music; a planner that ignored the music would sit near 20 %.
    assert!((0.8..0.9).contains(&rate), "overall match rate {rate}");
    // The E major scale (thumb on E and A / B) is the textbook case the planner must get.
    let e_major = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| {
            f["file"]
                .as_str()
                .unwrap()
                .ends_with("scales_e_major_fingering.txt")
        })
        .unwrap();
    assert!(e_major["rate"].as_f64().unwrap() > 0.85, "{e_major}");

    let table = tipiano(&["corpus", "plan", "--pig", files[0].to_str().unwrap()]);
    assert!(
        stdout(&table).contains("overall") && stdout(&table).contains("64–68 %"),
        "{}",
        stdout(&table)
    );
}

#[test]
fn a_bad_pig_line_names_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.txt");
    std::fs::write(&path, "//Version: PianoFingering_v170101\n0\t0.0\t0.5\tC4\t64\t80\t0\t1\n1\t0.5\t1.0\tD4\t64\t80\t0\t7\n").unwrap();
    let out = tipiano(&["corpus", "plan", "--pig", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let message = stderr(&out);
    assert!(
        message.contains("bad.txt") && message.contains("line 3") && message.contains("`finger`"),
        "{message}"
    );
    let missing = tipiano(&[
        "corpus",
        "plan",
        "--pig",
        dir.path().join("none.txt").to_str().unwrap(),
    ]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(stderr(&missing).contains("none.txt"));
}

fn performance(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/performances")
        .join(name)
}

/// `corpus hands --json` on `files`: the overall rate and each file's.
fn hands_rates(files: &[PathBuf]) -> (f64, Vec<f64>) {
    let mut args = vec!["corpus".to_string(), "hands".into(), "--json".into()];
    args.extend(files.iter().map(|f| f.display().to_string()));
    let out = tipiano(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rate = |r: &serde_json::Value| r["rate"].as_f64().unwrap();
    let files = v["files"].as_array().unwrap().iter().map(rate).collect();
    (rate(&v["overall"]), files)
}

#[test]
fn hands_are_assigned_as_the_pianist_and_the_editor_played_them() {
    // The one-track Mozart performance is the hand-labelled one without its track names:
    // every note the same (onset, key), so scoring the labelled file scores the raw one.
    let notes = |name: &str| -> Vec<(i64, u8)> {
        let mut n: Vec<_> = import::midi::read(&performance(name))
            .unwrap()
            .notes
            .iter()
            .map(|n| ((n.onset_s * 1000.0).round() as i64, n.key.midi()))
            .collect();
        n.sort();
        n
    };
    assert_eq!(
        notes("mozart_k265_var1_raw.mid"),
        notes("mozart_k265_var1_hands.mid")
    );
    let (mozart, _) = hands_rates(&[performance("mozart_k265_var1_hands.mid")]);
    assert!(mozart >= 0.95, "Mozart K.265: {mozart}");
    let (beringer, per_file) = hands_rates(&beringer());
    assert!(beringer >= 0.95, "Beringer's studies: {beringer}");
    assert!(per_file.iter().all(|&r| r > 0.8), "{per_file:?}");
    // Für Elise is not a goal: a left-hand arpeggio climbing into the right hand's range.
    let (elise, _) = hands_rates(&[performance("fuer_elise_hands.mid")]);
    assert!(elise > 0.9, "Für Elise: {elise}");

    let raw = performance("mozart_k265_var1_raw.mid");
    let out = tipiano(&["corpus", "hands", raw.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("mozart_k265_var1_raw.mid") && err.contains("named for no hand"),
        "{err}"
    );
}
