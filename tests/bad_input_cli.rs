//! Bad input to the annotation, prior and synthesis commands: a clear error naming the file
//! and field, a non-zero exit, and nothing written.

use crate::common::tipiano;
use data_schema::dataset::Dataset;
use data_schema::tables::frame_fingering::{self, FrameFingering};
use data_schema::tables::prior;
use data_schema::{FingeringCode, Key};

fn fails(args: &[&str], code: i32, expected: &[&str]) {
    crate::common::assert_fails(&tipiano(args), code, expected);
}

/// A dataset lacking a table every dataset has (its notes, its metadata) is refused by
/// `dataset check` with the file's path and the commands that write it, and the check writes
/// nothing.
#[test]
fn dataset_check_names_a_missing_table_and_its_writer() {
    let dir = tempfile::tempdir().unwrap();
    for table in ["notes.parquet", "metadata.csv"] {
        let root = dir.path().join(table);
        let r = root.to_str().unwrap();
        assert!(
            tipiano(&["corpus", "generate", "--out", r, "--pieces", "2"])
                .status
                .success()
        );
        let path = root.join(table);
        std::fs::remove_file(&path).unwrap();
        let before = crate::common::files_under(&root);
        fails(
            &["dataset", "check", r],
            1,
            &[
                path.to_str().unwrap(),
                "is missing: every dataset has it",
                "`tipiano import`, `corpus generate` or `synth --midi`",
            ],
        );
        assert_eq!(crate::common::files_under(&root), before, "{table}");
    }
}

#[test]
fn commands_refuse_missing_tables_and_malformed_files() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sim");
    let r = root.to_str().unwrap();
    assert!(
        tipiano(&["corpus", "generate", "--out", r, "--pieces", "3"])
            .status
            .success()
    );
    let dataset = Dataset::open(&root).unwrap();

    // Nothing extracted yet: the queue, the matrix and Stage 1 say what to run first.
    let csv = dir.path().join("q.csv");
    fails(
        &[
            "annot",
            "queue",
            "--dataset",
            r,
            "--out",
            csv.to_str().unwrap(),
        ],
        1,
        &["fingering.parquet", "tipiano annot extract"],
    );
    assert!(!csv.exists());
    fails(
        &["annot", "frames", "--dataset", r, "--source", "rule"],
        1,
        &["no `rule` fingering"],
    );
    fails(
        &[
            "synth",
            "--dataset",
            r,
            "--split",
            "train",
            "--out",
            dir.path().join("s1").to_str().unwrap(),
        ],
        1,
        &["splits.csv"],
    );
    assert!(tipiano(&["split", "--dataset", r]).status.success());
    fails(
        &[
            "synth",
            "--dataset",
            r,
            "--split",
            "train",
            "--out",
            dir.path().join("s1").to_str().unwrap(),
        ],
        1,
        &["prior.parquet", "tipiano prior build"],
    );
    fails(
        &[
            "demo",
            "--out",
            dir.path().join("d").to_str().unwrap(),
            "--pieces",
            "3",
        ],
        1,
        &["at least 4 pieces"],
    );

    // A review file without its checksum column, a review time that is not one, a file that
    // is not there.
    assert!(
        tipiano(&["annot", "extract", "--dataset", r])
            .status
            .success()
    );
    assert!(
        tipiano(&[
            "annot",
            "queue",
            "--dataset",
            r,
            "--out",
            csv.to_str().unwrap(),
            "--max",
            "5"
        ])
        .status
        .success()
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let cut: String = text
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
        .collect();
    let no_checksum = dir.path().join("no_checksum.csv");
    std::fs::write(&no_checksum, cut).unwrap();
    let before = std::fs::read(dataset.fingering_path()).unwrap();
    fails(
        &[
            "annot",
            "apply",
            no_checksum.to_str().unwrap(),
            "--dataset",
            r,
            "--reviewer",
            "x",
        ],
        1,
        &["no_checksum.csv", "line 1", "lacks column(s) checksum"],
    );
    fails(
        &[
            "annot",
            "apply",
            csv.to_str().unwrap(),
            "--dataset",
            r,
            "--reviewer",
            "x",
            "--at",
            "yesterday",
        ],
        2,
        &["not an ISO 8601 UTC time"],
    );
    fails(
        &[
            "annot",
            "apply",
            "/nonexistent/r1.csv",
            "--dataset",
            r,
            "--reviewer",
            "x",
        ],
        1,
        &["/nonexistent/r1.csv"],
    );
    fails(
        &[
            "annot",
            "apply",
            csv.to_str().unwrap(),
            "--dataset",
            r,
            "--reviewer",
            " ",
        ],
        1,
        &["--reviewer"],
    );
    assert_eq!(std::fs::read(dataset.fingering_path()).unwrap(), before);

    // A prior with an entry missing, a frame matrix of the wrong length: `dataset check` names them.
    assert!(
        tipiano(&["prior", "build", "--dataset", r])
            .status
            .success()
    );
    let mut entries = prior::read(&dataset.prior_path()).unwrap();
    entries.remove(17);
    prior::write(&dataset.prior_path(), &entries).unwrap();
    fails(
        &["dataset", "check", r],
        1,
        &["prior.parquet", "entry 17 of 880"],
    );
    fails(
        &["prior", "show", "--dataset", r],
        1,
        &["prior.parquet", "is missing"],
    );
    std::fs::remove_file(dataset.prior_path()).unwrap();
    let piece = data_schema::tables::metadata::read(&dataset.metadata_path(), dataset.info().fps)
        .unwrap()[0]
        .clone();
    let mut rows = vec![[FingeringCode::NONE; Key::COUNT]; piece.n_frames as usize - 1];
    rows[3][40] = FingeringCode::new(7).unwrap();
    let path = dataset.frames_path(&piece.piece_id);
    frame_fingering::write(&path, &FrameFingering { rows }).unwrap();
    let expected = format!(
        "{} frames, but metadata.csv says {}",
        piece.n_frames - 1,
        piece.n_frames
    );
    fails(
        &["dataset", "check", r],
        1,
        &[path.to_str().unwrap(), &expected],
    );
}

/// A corrupt Parquet table, as the fuzzing found them: one whose page header counts −1 values
/// (polars-parquet 0.55 aborted the process allocating for it) and ones on which polars'
/// decoder panics (a Thrift field of the wrong type, a bad length). Every reader names the
/// file and exits 1; nothing is written.
#[test]
fn a_corrupt_parquet_table_is_refused_by_name_not_a_crash() {
    let fixtures = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/parquet");
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sim");
    let r = root.to_str().unwrap();
    assert!(
        tipiano(&["corpus", "generate", "--out", r, "--pieces", "2"])
            .status
            .success()
    );
    let dataset = Dataset::open(&root).unwrap();
    // The writers' lock file stays between runs by design; anything else would be new.
    let files = || {
        let mut f = crate::common::files_under(&root);
        f.retain(|p| p.as_os_str() != ".tipiano.lock");
        f
    };
    let notes = std::fs::read(dataset.notes_path()).unwrap();
    for (fixture, expected) in [
        ("negative_num_values.parquet", "num_values is negative (-1)"),
        (
            "polars_panic_thrift_bool.parquet",
            "the Parquet decoder failed on it",
        ),
        (
            "polars_panic_unwrap.parquet",
            "the Parquet decoder failed on it",
        ),
    ] {
        std::fs::copy(fixtures.join(fixture), dataset.notes_path()).unwrap();
        let before = files();
        fails(&["dataset", "check", r], 1, &["notes.parquet", expected]);
        fails(
            &["annot", "extract", "--dataset", r],
            1,
            &["notes.parquet", expected],
        );
        fails(
            &["metrics", "f1", "--dataset", r],
            1,
            &["notes.parquet", expected],
        );
        assert_eq!(files(), before, "{fixture}: nothing written");
    }
    std::fs::write(dataset.notes_path(), notes).unwrap();
    // Two mutated tables that polars decodes into fewer rows than the file counts (a notes
    // table with an empty column, a fingering table whose columns hold 3 of 8 rows): a
    // release build indexed past them and panicked. A debug build of polars checks the frame
    // itself and panics inside the decoder, caught: either way an error naming the file.
    let short = ["but the file has", "the Parquet decoder failed on it"];
    for (fixture, table) in [
        ("polars_short_column.parquet", dataset.notes_path()),
        ("polars_short_table.parquet", dataset.truth_fingering_path()),
    ] {
        let kept = std::fs::read(&table).unwrap();
        std::fs::copy(fixtures.join(fixture), &table).unwrap();
        let before = files();
        let name = table.file_name().unwrap().to_str().unwrap();
        for args in [
            vec!["dataset", "check", r],
            vec!["metrics", "f1", "--dataset", r],
        ] {
            let out = tipiano(&args);
            let err = crate::common::stderr(&out);
            assert_eq!(out.status.code(), Some(1), "{fixture}: {err}");
            assert!(err.contains(name), "{fixture}: {err}");
            assert!(short.iter().any(|s| err.contains(s)), "{fixture}: {err}");
        }
        assert_eq!(files(), before, "{fixture}: nothing written");
        std::fs::write(&table, kept).unwrap();
    }
}

/// Every reader of a table validates it as `dataset check` does: a motion file with a fault
/// in a joint the command does not use (the wrist, when key contact needs the fingertips), or a
/// key mesh that is open or in another key's file, is refused by `dataset check`, `metrics f1`
/// and `annot extract` alike, by file and field, and nothing is written.
#[test]
fn every_reader_refuses_what_dataset_check_refuses() {
    let Some(python) = crate::common::python_with(&["pyarrow"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path().join("base");
    let b = base.to_str().unwrap();
    for args in [
        &[
            "corpus", "generate", "--out", b, "--pieces", "2", "--seed", "4",
        ][..],
        &["annot", "extract", "--dataset", b],
    ] {
        let out = tipiano(args);
        assert!(out.status.success(), "{}", crate::common::stderr(&out));
    }
    let piece = "sim-002";
    let copy = |name: &str| {
        let root = dir.path().join(name);
        let out = std::process::Command::new("cp")
            .args(["-r", b, root.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(out.status.success());
        root
    };
    // Motion files rewritten by pyarrow (whose statistics leave NaN out) with one fault each.
    let faults = [
        (
            "extra",
            "t = t.append_column('speed', pa.array([1.0] * t.num_rows))",
            "`speed`",
        ),
        (
            "partial",
            "t = t.drop(['index_pip_z'])",
            "index_pip has only some",
        ),
        ("null", "t = put(t, None)", "missing value"),
        ("inf", "t = put(t, math.inf)", "inf is not a finite number"),
        ("nan", "t = put(t, math.nan)", "NaN is not a finite number"),
    ];
    let mut cases = Vec::new();
    for (name, change, expected) in faults {
        let root = copy(name);
        let path = root.join(format!("motion/{piece}.parquet"));
        let script = format!(
            "import math, pyarrow as pa, pyarrow.parquet as pq\n\
             def put(t, v):\n    i = t.schema.get_field_index('wrist_x')\n    \
             c = t.column(i).to_pylist(); c[5] = v\n    \
             return t.set_column(i, 'wrist_x', pa.array(c, pa.float32()))\n\
             t = pq.read_table('{p}')\n{change}\npq.write_table(t, '{p}')\n",
            p = path.display()
        );
        let out = std::process::Command::new(&python)
            .args(["-c", &script])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", crate::common::stderr(&out));
        cases.push((root, vec![format!("{piece}.parquet"), expected.to_string()]));
    }
    // A NaN written by Tipiano's own writer, whose statistics carry it.
    let root = copy("nan-polars");
    let path = root.join(format!("motion/{piece}.parquet"));
    let motion = data_schema::tables::motion::read(&path).unwrap();
    let joints = motion.joints().to_vec();
    let mut left = motion.positions(data_schema::Hand::Left).to_vec();
    let wrist = motion.slot(data_schema::Joint::WRIST).unwrap();
    left[5 * joints.len() + wrist].x = f32::NAN;
    let right = motion.positions(data_schema::Hand::Right).to_vec();
    let broken = data_schema::tables::motion::Motion::new(joints, left, right).unwrap();
    data_schema::tables::motion::write(&path, &broken).unwrap();
    cases.push((
        root,
        vec![format!("{piece}.parquet"), "wrist_x".into(), "NaN".into()],
    ));
    // Key meshes: one open, two in each other's files.
    let root = copy("open-mesh");
    let mesh = root.join("piano/40.obj");
    let text = std::fs::read_to_string(&mesh).unwrap();
    let first_face = text.find("\nf ").unwrap();
    let end = text[first_face + 1..].find('\n').unwrap() + first_face + 1;
    std::fs::write(&mesh, format!("{}{}", &text[..first_face], &text[end..])).unwrap();
    cases.push((
        root,
        vec!["40.obj".into(), "the mesh of C#4: its top is open".into()],
    ));
    let root = copy("swapped-mesh");
    let (a, c) = (root.join("piano/40.obj"), root.join("piano/42.obj"));
    let (ta, tc) = (std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    std::fs::write(&a, tc).unwrap();
    std::fs::write(&c, ta).unwrap();
    cases.push((root, vec!["40.obj".into(), "not in key order".into()]));

    for (root, expected) in &cases {
        let r = root.to_str().unwrap();
        let expected: Vec<&str> = expected.iter().map(String::as_str).collect();
        let fingering = std::fs::read(root.join("fingering.parquet")).unwrap();
        fails(&["dataset", "check", r], 1, &expected);
        fails(&["metrics", "f1", "--dataset", r], 1, &expected);
        fails(&["annot", "extract", "--dataset", r], 1, &expected);
        assert_eq!(
            std::fs::read(root.join("fingering.parquet")).unwrap(),
            fingering,
            "{r}"
        );
    }

    // Without key meshes the standard keyboard stands in, and every report says so.
    let root = copy("no-piano");
    std::fs::remove_dir_all(root.join("piano")).unwrap();
    let r = root.to_str().unwrap();
    let out = tipiano(&["metrics", "f1", "--dataset", r]);
    assert!(crate::common::stdout(&out).contains("has no piano/ folder"));
    let out = tipiano(&["metrics", "f1", "--dataset", r, "--json"]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["piano"], "standard");
    let out = tipiano(&["annot", "extract", "--dataset", r, "--json"]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["piano"], "standard");
    let out = tipiano(&["metrics", "f1", "--dataset", b, "--json"]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["piano"], "dataset");
}
