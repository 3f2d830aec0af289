//! End-to-end tests of the `tipiano` binary: what a user types, what they see, exit codes.

use crate::common::{assert_fails, stderr, stdout, tipiano, write_tiny_dataset};
use data_schema::Key;
use data_schema::keyboard::Keyboard;
use data_schema::mesh::PianoMesh;

#[test]
fn help_lists_the_working_subcommands_with_examples() {
    let out = tipiano(&["--help"]);
    assert!(out.status.success());
    let text = stdout(&out);
    for expected in [
        "piano",
        "dataset",
        "annot",
        "demo",
        "Examples:",
        "tipiano demo",
        "tipiano annot queue --dataset",
    ] {
        assert!(text.contains(expected), "help lacks `{expected}`:\n{text}");
    }
}

#[test]
fn usage_errors_exit_with_2() {
    assert_eq!(tipiano(&["piano", "frobnicate"]).status.code(), Some(2));
    assert_eq!(
        tipiano(&["piano", "mesh"]).status.code(),
        Some(2),
        "--out is required"
    );
}

#[test]
fn piano_mesh_writes_88_closed_meshes_that_read_back_as_the_standard_keyboard() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("piano");
    let out = tipiano(&[
        "piano",
        "mesh",
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let report: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(report["keys"], 88);
    assert!(
        // FürElise's piano: A0 from 1.2 mm to C8 at 1229.8 mm (51 pitches of 23.64 mm and a key).
        (report["width_m"].as_f64().unwrap() - 1.22854).abs() < 1e-5,
        "{report}"
    );
    for key in Key::all() {
        assert!(out_dir.join(format!("{}.obj", key.index())).is_file());
    }
    // The files, read back, describe the keyboard they were made from.
    let keyboard = PianoMesh::read_dir(&out_dir).unwrap().keyboard();
    for (read, standard) in keyboard.keys().iter().zip(Keyboard::standard().keys()) {
        let (a, b) = (read.outline.bounds(), standard.outline.bounds());
        assert!(
            a.0.distance(b.0) < 1e-6 && a.1.distance(b.1) < 1e-6,
            "{}",
            read.key
        );
        assert!((read.top_z - standard.top_z).abs() < 1e-6, "{}", read.key);
        assert_eq!(
            read.outline.points().len(),
            standard.outline.points().len(),
            "{}",
            read.key
        );
    }
}

#[test]
fn piano_info_reports_a_mesh_folder_and_names_a_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    PianoMesh::standard().write_dir(dir.path()).unwrap();
    let out = tipiano(&[
        "piano",
        "info",
        "--mesh",
        dir.path().to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(rows[39]["name"], "C4");
    assert_eq!(rows[39]["midi"], 60);
    assert_eq!(rows[40]["black"], true);
    assert!((rows[40]["top_z_mm"].as_f64().unwrap() - 10.0).abs() < 1e-3);

    std::fs::remove_file(dir.path().join("87.obj")).unwrap();
    let out = tipiano(&["piano", "info", "--mesh", dir.path().to_str().unwrap()]);
    assert_fails(&out, 1, &["87.obj"]);
}

#[test]
fn dataset_check_summarises_a_valid_dataset() {
    let dir = tempfile::tempdir().unwrap();
    write_tiny_dataset(dir.path());
    let out = tipiano(&["dataset", "check", dir.path().to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let report: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(report["pieces"], 2);
    assert_eq!(report["notes"], 8);
    assert_eq!(report["fingered_notes"], 8);
    assert_eq!(report["splits"], serde_json::json!([1, 0, 1]));
    assert_eq!(
        report["motion_frames"],
        2 * 120,
        "2 s at 59.94 fps is 120 frames, per piece"
    );
    assert_eq!(report["piano"]["keys"], 88);
    let text = stdout(&tipiano(&[
        "dataset",
        "check",
        dir.path().to_str().unwrap(),
    ]));
    assert!(
        text.contains("valid") && text.contains("1 train / 0 val / 1 test"),
        "{text}"
    );
}

#[test]
fn dataset_check_names_the_file_and_row_of_a_cross_table_problem() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = write_tiny_dataset(dir.path());
    // A fingering row for a note that does not exist.
    let mut rows = data_schema::tables::fingering::read(&dataset.fingering_path()).unwrap();
    rows[5].note_id = 99;
    data_schema::tables::fingering::write(&dataset.fingering_path(), &rows).unwrap();
    let out = tipiano(&["dataset", "check", dir.path().to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("fingering.parquet, row 5 (0-based), field `note_id`: note 99 of piece p2 is not in notes.parquet"), "{err}");
}

#[test]
fn dataset_check_refuses_motion_of_the_wrong_length() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = write_tiny_dataset(dir.path());
    let p1 = data_schema::PieceId::new("p1").unwrap();
    let motion = data_schema::tables::motion::read(&dataset.motion_path(&p1)).unwrap();
    let short = data_schema::tables::motion::Motion::new(
        motion.joints().to_vec(),
        motion.positions(data_schema::Hand::Left)[..21 * 100].to_vec(),
        motion.positions(data_schema::Hand::Right)[..21 * 100].to_vec(),
    )
    .unwrap();
    data_schema::tables::motion::write(&dataset.motion_path(&p1), &short).unwrap();
    let out = tipiano(&["dataset", "check", dir.path().to_str().unwrap()]);
    assert_fails(
        &out,
        1,
        &["p1.parquet, field `frame`: 100 frames, but metadata.csv says 120"],
    );
}

#[test]
fn dataset_schema_lists_every_table() {
    let out = tipiano(&["dataset", "schema", "--json"]);
    assert!(out.status.success());
    let tables: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(tables["notes.parquet"][4]["name"], "pitch");
    assert_eq!(tables["fingering.parquet"][2]["name"], "code");
    assert!(tables["metadata.csv"].as_array().unwrap().len() == 8);
    // Once left out: the prior, and the windows file Rust writes for the trainer.
    assert_eq!(tables["prior.parquet"][4]["name"], "basis");
    assert_eq!(
        tables["windows.parquet (synth windows --out)"][0]["name"],
        "piece_id"
    );
}

/// Every table file the workflow writes is what `dataset schema` says, read back by pyarrow:
/// the columns in order and of the contract's types. Writers name their columns from the
/// same lists the schema prints; this holds the two equal on files, written by every step
/// from `corpus generate` to `synth windows`.
#[test]
fn every_table_written_is_the_schema_s() {
    let Some(python) = crate::common::python_with(&["pyarrow"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = crate::common::mozart_corpus(dir.path());
    let r = root.to_str().unwrap();
    let windows = dir.path().join("windows.parquet");
    for args in [
        vec!["annot", "extract", "--dataset", r],
        vec!["annot", "boundaries", "--dataset", r],
        vec!["annot", "frames", "--dataset", r],
        vec!["split", "--dataset", r, "--ratios", "1/0/0"],
        vec!["prior", "build", "--dataset", r],
        vec![
            "synth",
            "windows",
            "--dataset",
            r,
            "--out",
            windows.to_str().unwrap(),
        ],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    let schema = dir.path().join("schema.json");
    std::fs::write(&schema, tipiano(&["dataset", "schema", "--json"]).stdout).unwrap();
    let checked = crate::common::run_python(
        &python,
        "tests/schema_with_pyarrow.py",
        &[schema.as_os_str(), root.as_os_str(), windows.as_os_str()],
    );
    let mut checked: Vec<&str> = checked.lines().collect();
    checked.sort();
    assert_eq!(
        checked,
        [
            "boundaries.parquet",
            "fingering.parquet",
            "frames/<piece>.parquet",
            "metadata.csv",
            "motion/<piece>.parquet",
            "notes.parquet",
            "prior.parquet",
            "splits.csv",
            "truth/<piece>.parquet",
            "truth_boundaries.parquet",
            "truth_fingering.parquet",
            "windows.parquet (synth windows --out)",
        ]
    );
}
