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
    // Published PIG models reach 64–68 %; a planner that ignored the music would sit near 20 %.
    assert!((0.6..0.9).contains(&rate), "overall match rate {rate}");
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
