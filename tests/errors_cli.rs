//! How results and errors reach a user: errors printed once with their causes, library errors
//! saying what is wrong and the command line which command mends it; standard output that ends
//! quietly on a closed pipe and loudly on a full disk; rewritten files keeping their mode.

use crate::common::{assert_fails, stderr, tipiano, write_tiny_dataset};

#[test]
fn an_io_error_is_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("tiny");
    write_tiny_dataset(&root);
    let r = root.to_str().unwrap();
    // A folder that exists, without the piece's file.
    let nowhere = dir.path().join("no-such-motion");
    std::fs::create_dir(&nowhere).unwrap();
    let out = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        r,
        "--motion",
        nowhere.to_str().unwrap(),
    ]);
    assert_fails(&out, 1, &["no-such-motion", "p1.parquet"]);
    let err = stderr(&out);
    let reason = "No such file or directory";
    assert_eq!(err.matches(reason).count(), 1, "{err}");
}

#[test]
fn a_missing_step_is_named_by_the_command_line_not_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("tiny");
    write_tiny_dataset(&root);
    std::fs::remove_file(root.join("splits.csv")).unwrap();
    let r = root.to_str().unwrap();
    let out = tipiano(&["metrics", "f1", "--dataset", r, "--split", "test"]);
    assert_fails(
        &out,
        1,
        &[
            "no splits.csv, so no `test` split",
            "hint: run `tipiano split` first",
        ],
    );
    let first = stderr(&out).lines().next().unwrap().to_string();
    assert!(
        !first.contains("tipiano"),
        "the library's own words: {first}"
    );

    let out = tipiano(&["synth", "--dataset", r, "--split", "train", "--out", "x"]);
    assert_fails(&out, 1, &["splits.csv", "hint: run `tipiano split` first"]);
    let split = tipiano(&["split", "--dataset", r, "--ratios", "1/0/1"]);
    assert!(split.status.success(), "{}", stderr(&split));
    let out_dir = dir.path().join("stage1");
    let out = tipiano(&["synth", "--dataset", r, "--out", out_dir.to_str().unwrap()]);
    assert_fails(
        &out,
        1,
        &[
            "prior.parquet",
            "no prior has been built",
            "hint: run `tipiano prior build` first",
        ],
    );
    assert!(!out_dir.exists(), "nothing is written without a prior");
}

#[test]
fn an_audit_line_that_does_not_parse_is_an_error_not_left_out() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("tiny");
    write_tiny_dataset(&root);
    let r = root.to_str().unwrap();
    assert!(
        tipiano(&["annot", "status", "--dataset", r])
            .status
            .success()
    );
    // A decision naming a piece id no dataset can have (and a pass that does not exist).
    let line = r#"{"kind":"decision","batch":1,"piece_id":"../p1","note_id":0,"pass":"r1","reviewer":"ann","at":"2026-12-13T09:00:00Z","old_code":7,"old_source":"rule","new_code":8,"outcome":"changed","file":"q.csv"}"#;
    std::fs::write(root.join("audit.jsonl"), format!("{line}\n")).unwrap();
    let out = tipiano(&["annot", "status", "--dataset", r]);
    assert_fails(&out, 1, &["audit.jsonl, line 1", "not a piece id"]);
    // `dataset check` refuses a log that is not one at all, as `status` does.
    std::fs::write(
        root.join("audit.jsonl"),
        "{\"kind\":\"commit\",\"batch\":1}\nnot json\n",
    )
    .unwrap();
    let out = tipiano(&["dataset", "check", r]);
    assert_fails(&out, 1, &["audit.jsonl, line 2", "not an audit entry"]);
    let line = line.replace("../p1", "p1").replace("\"r1\"", "\"r4\"");
    std::fs::write(root.join("audit.jsonl"), format!("{line}\n")).unwrap();
    let out = tipiano(&["annot", "status", "--dataset", r]);
    assert_fails(
        &out,
        1,
        &["audit.jsonl, line 1", "`r4` is not one of r1, r2, r3"],
    );
}

/// Runs the binary with `args` and its standard output sent to `stdout`.
fn run_with_stdout(args: &[&str], stdout: std::process::Stdio) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_tipiano"))
        .args(args)
        .stdout(stdout)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap()
}

#[test]
fn a_closed_pipe_is_a_quiet_normal_end() {
    // `tipiano piano info | true`: the reader is gone before the first line is written.
    for args in [&["piano", "info"][..], &["dataset", "schema", "--json"]] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = run_with_stdout(args, writer.into());
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        assert_eq!(stderr(&out), "", "{args:?}");
    }
}

#[test]
fn a_full_standard_output_is_an_error_that_says_so() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = run_with_stdout(&["dataset", "schema"], full.into());
    assert_fails(
        &out,
        1,
        &[
            "standard output",
            "No space left on device",
            "the command finished, but what it printed was lost",
        ],
    );
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
}

#[cfg(unix)]
#[test]
fn a_rewritten_table_keeps_its_file_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("tiny");
    let dataset = write_tiny_dataset(&root);
    let path = dataset.fingering_path();
    // A lab shares the annotation with its group, read-only.
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
    let before = std::fs::read(&path).unwrap();
    let out = tipiano(&["annot", "extract", "--dataset", root.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_ne!(
        std::fs::read(&path).unwrap(),
        before,
        "the table was rewritten"
    );
    let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
}

#[test]
fn splits_and_priors_without_sense_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("tiny");
    let dataset = write_tiny_dataset(&root);
    let r = root.to_str().unwrap();
    let out = tipiano(&["split", "--dataset", r, "--ratios", "0/0/0", "--force"]);
    assert_fails(&out, 2, &["0/0/0", "add up to nothing"]);
    let built = tipiano(&["prior", "build", "--dataset", r]);
    assert!(built.status.success(), "{}", stderr(&built));
    let prior = std::fs::read(dataset.prior_path()).unwrap();
    // Everything in the test split: legal (a model judged on all pieces), but nothing to learn
    // a prior from, and the prior built before must stay.
    let out = tipiano(&["split", "--dataset", r, "--ratios", "0/0/2", "--force"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = tipiano(&["prior", "build", "--dataset", r]);
    assert_fails(&out, 1, &["splits.csv", "the training split has no pieces"]);
    assert_eq!(std::fs::read(dataset.prior_path()).unwrap(), prior);
}

#[test]
fn a_prior_table_beside_another_build_s_description_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("tiny");
    write_tiny_dataset(&root);
    let r = root.to_str().unwrap();
    let json = root.join("prior.json");
    assert!(
        tipiano(&["prior", "build", "--dataset", r])
            .status
            .success()
    );
    let first = std::fs::read_to_string(&json).unwrap();
    assert!(first.contains("\"table\": \"fnv1a64:"), "{first}");
    let built = tipiano(&["prior", "build", "--dataset", r, "--allow-leakage"]);
    assert!(built.status.success(), "{}", stderr(&built));
    // A disk that filled after the new table was written, before its description was.
    std::fs::write(&json, &first).unwrap();
    let out_dir = dir.path().join("s1");
    let o = out_dir.to_str().unwrap();
    for args in [
        &["prior", "show", "--dataset", r][..],
        &["synth", "--dataset", r, "--out", o],
        &["dataset", "check", r],
    ] {
        assert_fails(
            &tipiano(args),
            1,
            &["prior.json", "field `table`", "come from different builds"],
        );
    }
    assert!(!out_dir.exists());
    // A description from before the fingerprint was kept is read as it is.
    let legacy: String = first
        .lines()
        .filter(|l| !l.contains("\"table\""))
        .collect::<Vec<_>>()
        .join("\n")
        .replace("],\n}", "]\n}");
    std::fs::write(&json, legacy).unwrap();
    let out = tipiano(&["prior", "show", "--dataset", r]);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn sizes_from_the_command_line_are_bounded_before_anything_is_made() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = out.to_str().unwrap();
    for (args, words) in [
        (
            &["--pieces", "2", "--pianists", "4000000000"][..],
            "4000000000 pianists: at most 1000",
        ),
        (&["--pieces", "100000"], "100000 pieces: at most 2000"),
    ] {
        let mut all = vec!["corpus", "generate", "--out", o];
        all.extend(args);
        assert_fails(&tipiano(&all), 1, &[words]);
        assert!(!out.exists(), "nothing was made");
    }
}

#[test]
fn files_a_command_writes_are_not_replaced_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("tiny");
    write_tiny_dataset(&root);
    let r = root.to_str().unwrap();
    let pig = dir.path().join("p1.txt");
    let csv = dir.path().join("per_piece.csv");
    let (p, c) = (pig.to_str().unwrap(), csv.to_str().unwrap());
    let export = ["export", "pig", "--dataset", r, "--piece", "p1", "--out", p];
    let f1 = ["metrics", "f1", "--dataset", r, "--per-piece", c];
    for args in [&export[..], &f1[..]] {
        let out = tipiano(args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    for (args, path) in [(&export[..], &pig), (&f1[..], &csv)] {
        std::fs::write(path, "someone's work").unwrap();
        let out = tipiano(args);
        assert_fails(&out, 1, &["already exists", "--force"]);
        assert_eq!(std::fs::read_to_string(path).unwrap(), "someone's work");
        let forced: Vec<&str> = args.iter().copied().chain(["--force"]).collect();
        let out = tipiano(&forced);
        assert!(out.status.success(), "{forced:?}: {}", stderr(&out));
        assert_ne!(std::fs::read_to_string(path).unwrap(), "someone's work");
    }
    let out = tipiano(&["export", "pig", "--dataset", r, "--piece", "p1", "--out", r]);
    assert_fails(&out, 1, &["is a folder"]);
}

#[test]
fn a_file_where_a_folder_should_be_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.txt");
    std::fs::write(&file, "a user's file").unwrap();
    let f = file.to_str().unwrap();
    let inside = file.join("sim");
    for (args, words) in [
        (
            vec!["corpus", "generate", "--out", f, "--pieces", "2"],
            "is a file: give a new folder",
        ),
        (
            vec![
                "corpus",
                "generate",
                "--out",
                inside.to_str().unwrap(),
                "--pieces",
                "2",
            ],
            "is a file, so",
        ),
        (vec!["piano", "mesh", "--out", f], "is a file, so"),
    ] {
        assert_fails(&tipiano(&args), 1, &["notes.txt", words]);
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "a user's file");
    }
}
