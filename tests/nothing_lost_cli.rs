//! Nothing a user owns is ever overwritten, and an installed `tipiano` works anywhere: one test
//! per class of the defects a careful user's hostile and careless inputs found (outputs over a
//! dataset's own files, panics, unbounded reads, wrong results accepted silently, read-only
//! datasets and locks, a binary tied to its checkout), and the messages that said too little.

use crate::common::{
    N, assert_fails, copy_dir, files_under, midi, n, python_with, stderr, stdout, tipiano,
    write_tiny_dataset,
};
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::{self, NoteFingering};
use data_schema::tables::notes;
use data_schema::{FingeringCode, Hand};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// A scale of `count` quarter-ish notes from `from`, in one hand's range.
fn line(from: u8, count: u8, start: u32) -> Vec<N> {
    (0..count)
        .map(|i| {
            n(
                start + 240 * u32::from(i),
                220,
                from + [0, 2, 4, 5, 7, 9, 11, 12][usize::from(i % 8)],
            )
        })
        .collect()
}

/// Runs `tipiano` with `args`, killed after `limit`: a hang is a failure, not a stuck test.
fn within(limit: Duration, args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tipiano"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > limit {
            child.kill().unwrap();
            panic!("{args:?} still ran after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// Every file of `root` with its bytes, to see that a command changed none.
fn snapshot(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    files_under(root)
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(root.join(&p)).unwrap();
            (p, bytes)
        })
        .collect()
}

/// The tiny dataset with its prior built: ready for `synth`.
fn tiny_with_prior(dir: &Path) -> PathBuf {
    let root = dir.join("d");
    write_tiny_dataset(&root);
    let out = tipiano(&["prior", "build", "--dataset", root.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    root
}

#[test]
fn synth_never_writes_over_a_datasets_motion_nor_a_folder_it_did_not_make() {
    let dir = tempfile::tempdir().unwrap();
    let root = tiny_with_prior(dir.path());
    let r = root.to_str().unwrap();
    let before = snapshot(&root);
    let synth = |out: &Path, extra: &[&str]| {
        let mut args = vec!["synth", "--dataset", r, "--stage", "1"];
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(extra);
        tipiano(&args)
    };
    // The captured motion and the truth: refused, with or without --force, naming the owner.
    for (own, owner) in [("motion", "tipiano import"), ("truth", "corpus generate")] {
        for force in [&[][..], &["--force"]] {
            assert_fails(
                &synth(&root.join(own), force),
                1,
                &[
                    &format!("`{own}` of the dataset"),
                    owner,
                    "not even to be replaced",
                ],
            );
        }
    }
    assert_eq!(snapshot(&root), before, "the dataset is as it was");
    // A folder of someone's motion files: never replaced, --force or not.
    let theirs = dir.path().join("theirs");
    std::fs::create_dir(&theirs).unwrap();
    std::fs::write(
        theirs.join("p2.parquet"),
        "a Stage-4 result of another program",
    )
    .unwrap();
    for force in [&[][..], &["--force"]] {
        assert_fails(&synth(&theirs, force), 1, &["theirs", ".tipiano-synth"]);
    }
    assert_eq!(
        std::fs::read_to_string(theirs.join("p2.parquet")).unwrap(),
        "a Stage-4 result of another program"
    );
    // synth's own folder: replaced with --force only.
    let ours = dir.path().join("ours");
    assert!(synth(&ours, &[]).status.success());
    let first = std::fs::read(ours.join("p2.parquet")).unwrap();
    assert_fails(&synth(&ours, &[]), 1, &["ours", "--force"]);
    assert_eq!(std::fs::read(ours.join("p2.parquet")).unwrap(), first);
    let again = synth(&ours, &["--force"]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(ours.join(".tipiano-synth").is_file());
}

#[test]
fn outputs_never_replace_a_datasets_own_files_and_read_only_commands_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let root = tiny_with_prior(dir.path());
    let r = root.to_str().unwrap();
    let before = snapshot(&root);
    // `prior show` writes nothing unless asked; `dataset check` and `metrics` never.
    for args in [
        vec!["prior", "show", "--dataset", r],
        vec!["dataset", "check", r],
        vec!["metrics", "f1", "--dataset", r],
        vec!["annot", "status", "--dataset", r],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        assert_eq!(snapshot(&root), before, "{args:?} wrote into the dataset");
    }
    let own = |name: &str| root.join(name).display().to_string();
    let (fingering, notes) = (own("fingering.parquet"), own("notes.parquet"));
    for (args, owner) in [
        (
            vec![
                "prior",
                "show",
                "--dataset",
                r,
                "--svg",
                &fingering,
                "--force",
            ],
            "annot extract",
        ),
        (
            vec![
                "synth",
                "windows",
                "--dataset",
                r,
                "--out",
                &notes,
                "--force",
            ],
            "tipiano import",
        ),
        (
            vec![
                "export",
                "pig",
                "--dataset",
                r,
                "--piece",
                "p1",
                "--out",
                &fingering,
                "--force",
            ],
            "annot extract",
        ),
        (
            vec![
                "export",
                "gltf",
                "--dataset",
                r,
                "--piece",
                "p1",
                "--out",
                &fingering,
                "--force",
            ],
            "annot extract",
        ),
        (
            vec![
                "view",
                "--dataset",
                r,
                "--piece",
                "p1",
                "--out",
                &notes,
                "--force",
            ],
            "tipiano import",
        ),
        (
            vec![
                "metrics",
                "f1",
                "--dataset",
                r,
                "--per-piece",
                &own("splits.csv"),
                "--force",
            ],
            "tipiano split",
        ),
        (
            vec!["piano", "mesh", "--out", &own("piano"), "--force"],
            "tipiano import",
        ),
    ] {
        assert_fails(&tipiano(&args), 1, &[owner, "not even to be replaced"]);
    }
    assert_eq!(snapshot(&root), before, "no table was replaced");
    // An output that exists is replaced only with --force.
    let mine = dir.path().join("mine.svg");
    std::fs::write(&mine, "my drawing").unwrap();
    let show = [
        "prior",
        "show",
        "--dataset",
        r,
        "--svg",
        mine.to_str().unwrap(),
    ];
    assert_fails(&tipiano(&show), 1, &["mine.svg", "--force"]);
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "my drawing");
    let forced: Vec<&str> = show.iter().copied().chain(["--force"]).collect();
    assert!(tipiano(&forced).status.success());
    assert!(std::fs::read_to_string(&mine).unwrap().starts_with("<svg"));
}

#[test]
fn more_than_ten_notes_at_once_with_no_hands_named_take_hands_without_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    // A six-note chord doubled on a second channel (as notation software exports one), a plain
    // eleven- and twelve-note chord, on one unnamed track.
    let mut notes = Vec::new();
    for (i, p) in [48u8, 52, 55, 60, 64, 67].into_iter().enumerate() {
        notes.push(n(0, 900, p));
        notes.push(N {
            channel: 1,
            ..n(2 * i as u32, 900, p)
        });
    }
    for (start, count) in [(1920u32, 11u8), (3840, 12)] {
        for i in 0..count {
            notes.push(n(start, 900, 36 + 4 * i));
        }
    }
    let file = dir.path().join("chords.mid");
    std::fs::write(&file, midi(&[("", notes)])).unwrap();
    let out = dir.path().join("out");
    let report = json(&tipiano(&[
        "synth",
        "--midi",
        file.to_str().unwrap(),
        "--stage",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(report["import"]["notes"], 6 + 11 + 12, "{report}");
    assert_eq!(report["import"]["skipped"]["doubled"], 6, "{report}");
    assert_eq!(report["hands"]["none"], 29);
    // The same file through the simulated pianist.
    let sim = dir.path().join("sim");
    let generate = tipiano(&[
        "corpus",
        "generate",
        "--out",
        sim.to_str().unwrap(),
        "--midi",
        file.to_str().unwrap(),
    ]);
    assert!(generate.status.success(), "{}", stderr(&generate));
}

#[test]
fn inputs_that_are_not_files_or_are_too_large_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mkfifo = |path: &Path| {
        assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
    };
    let limit = Duration::from_secs(60);
    // A FIFO and /dev/zero as MIDI files: refused at once, not a hang or an endless read.
    let fifo = d.join("pipe.mid");
    mkfifo(&fifo);
    let out_dir = d.join("out");
    for (midi, words) in [
        (fifo.to_str().unwrap(), "a FIFO"),
        ("/dev/zero", "a device"),
    ] {
        let args = ["synth", "--midi", midi, "--out", out_dir.to_str().unwrap()];
        assert_fails(&within(limit, &args), 1, &[midi, words, "a MIDI file"]);
    }
    // A file past its reader's cap, named with the cap (a sparse file: no disk used).
    let huge = d.join("huge.mid");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(65 << 20)
        .unwrap();
    let args = [
        "synth",
        "--midi",
        huge.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ];
    assert_fails(
        &within(limit, &args),
        1,
        &["huge.mid", "65.0 MiB", "64.0 MiB", "a MIDI file"],
    );
    assert!(!out_dir.exists(), "nothing written");
    // Models: an ONNX file padded with zeros (its card vouching for it), and one that is a FIFO.
    let root = tiny_with_prior(d);
    let r = root.to_str().unwrap();
    let models = d.join("models");
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/models/huge"),
        &models,
    );
    let mut padded = std::fs::read(models.join("r1.onnx")).unwrap();
    padded.resize(padded.len() + (512 << 20), 0);
    std::fs::write(models.join("r1.onnx"), &padded).unwrap();
    let card = models.join("r1.json");
    let mut fields: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&card).unwrap()).unwrap();
    fields["sha256"] = onnx::store::sha256(&padded).into();
    std::fs::write(&card, fields.to_string()).unwrap();
    let stage2 = |models: &Path| {
        let out = d.join("s2");
        within(
            limit,
            &[
                "synth",
                "--dataset",
                r,
                "--stage",
                "2",
                "--models",
                models.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        )
    };
    assert_fails(
        &stage2(&models),
        1,
        &["r1.onnx", "more than the 256.0 MiB", "an ONNX model"],
    );
    padded.truncate(padded.len() - (384 << 20));
    std::fs::write(models.join("r1.onnx"), &padded).unwrap();
    fields["sha256"] = onnx::store::sha256(&padded).into();
    std::fs::write(&card, fields.to_string()).unwrap();
    assert_fails(&stage2(&models), 1, &["r1.onnx", "not a usable ONNX model"]);
    std::fs::remove_file(models.join("r1.onnx")).unwrap();
    mkfifo(&models.join("r1.onnx"));
    assert_fails(&stage2(&models), 1, &["r1.onnx", "a FIFO"]);
    // A motion file that is a FIFO.
    let motion = d.join("motion");
    std::fs::create_dir(&motion).unwrap();
    for piece in ["p1", "p2"] {
        mkfifo(&motion.join(format!("{piece}.parquet")));
    }
    let args = [
        "metrics",
        "f1",
        "--dataset",
        r,
        "--motion",
        motion.to_str().unwrap(),
    ];
    assert_fails(&within(limit, &args), 1, &[".parquet", "a FIFO"]);
}

#[test]
fn doubled_notes_are_merged_on_import_and_a_key_never_sounds_twice() {
    let dir = tempfile::tempdir().unwrap();
    // C4 struck on two channels 3 ms apart, then a scale: the C4 is one note, fingered once.
    let mut right = line(60, 8, 960);
    right.push(N {
        channel: 1,
        ..n(963, 200, 60)
    });
    let file = dir.path().join("doubled.mid");
    std::fs::write(&file, midi(&[("Right Hand", right)])).unwrap();
    let out = dir.path().join("imported");
    let o = out.to_str().unwrap();
    let report = json(&tipiano(&[
        "import",
        "midi",
        file.to_str().unwrap(),
        "--out",
        o,
        "--period",
        "classical",
        "--difficulty",
        "3",
        "--json",
    ]));
    assert_eq!(report["summary"]["skipped"]["doubled"], 1, "{report}");
    assert_eq!(report["summary"]["notes"], 8);
    let text = tipiano(&[
        "import",
        "midi",
        file.to_str().unwrap(),
        "--out",
        dir.path().join("again").to_str().unwrap(),
        "--period",
        "classical",
        "--difficulty",
        "3",
    ]);
    assert!(
        stdout(&text).contains("1 notes doubled"),
        "{}",
        stdout(&text)
    );
    assert!(tipiano(&["dataset", "check", o]).status.success());
    // Two notes of one key sounding at once, written by hand: `dataset check` refuses them.
    let dataset = Dataset::open(&out).unwrap();
    let mut all = notes::read(&dataset.notes_path()).unwrap();
    let mut second = all[0].clone();
    second.note_id = 99;
    second.onset_s += 0.004;
    all.push(second);
    notes::write(&dataset.notes_path(), &all).unwrap();
    assert_fails(
        &tipiano(&["dataset", "check", o]),
        1,
        &[
            "notes.parquet",
            "notes 0 and 99",
            "both sound C4",
            "onset_s",
        ],
    );
}

#[test]
fn a_fingering_that_contradicts_a_notes_hand_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Two named tracks; a fingering CSV giving a left-hand note a right-hand finger (10).
    let file = dir.path().join("two.mid");
    std::fs::write(
        &file,
        midi(&[
            ("Right Hand", line(72, 4, 0)),
            ("Left Hand", line(48, 4, 0)),
        ]),
    )
    .unwrap();
    let csv = dir.path().join("fingers.csv");
    let mut rows = String::from("onset_s,pitch,finger\n");
    for (i, (r, l)) in [(72, 48), (74, 50), (76, 52), (77, 53)]
        .into_iter()
        .enumerate()
    {
        let t = 0.25 * i as f64;
        rows.push_str(&format!(
            "{t},{r},{}\n{t},{l},{}\n",
            6 + i,
            if i == 2 { 10 } else { 5 - i }
        ));
    }
    std::fs::write(&csv, rows).unwrap();
    let out = dir.path().join("out");
    let args = [
        "synth",
        "--midi",
        file.to_str().unwrap(),
        "--fingering",
        csv.to_str().unwrap(),
        "--stage",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    assert_fails(
        &tipiano(&args),
        1,
        &["fingers.csv", "line 7", "finger 10", "left hand"],
    );
    assert!(!out.exists());
    // In a dataset: a truth fingering of the other hand than the note's is refused by check.
    let root = dir.path().join("tiny");
    let dataset = write_tiny_dataset(&root);
    let mut rows = fingering::read(&dataset.fingering_path()).unwrap();
    let note = rows
        .iter()
        .position(|r| r.code.hand() == Some(Hand::Left))
        .unwrap();
    rows[note] = NoteFingering::truth(
        rows[note].piece_id.clone(),
        rows[note].note_id,
        FingeringCode::new(10).unwrap(),
    );
    fingering::write(&dataset.fingering_path(), &rows).unwrap();
    assert_fails(
        &tipiano(&["dataset", "check", root.to_str().unwrap()]),
        1,
        &[
            "fingering.parquet",
            &format!("row {note}"),
            "is the left hand's in notes.parquet",
            "finger 10",
        ],
    );
}

#[test]
fn every_reader_of_motion_checks_its_frames_and_names_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("d");
    let dataset = write_tiny_dataset(&root);
    let r = root.to_str().unwrap();
    let meta = &dataset.pieces(None).unwrap()[0];
    let whole = dataset
        .read_whole_motion(&data_schema::dataset::MotionSource::Captured, meta)
        .unwrap();
    // Half the frames, in a folder given as --motion.
    let half = dir.path().join("half");
    let n = whole.n_frames() / 2;
    let [l, r_] = Hand::BOTH.map(|h| {
        (0..n)
            .flat_map(|t| whole.frame(h, t).to_vec())
            .collect::<Vec<_>>()
    });
    let cut = data_schema::tables::motion::Motion::new(whole.joints().to_vec(), l, r_).unwrap();
    data_schema::tables::motion::write(&half.join("p1.parquet"), &cut).unwrap();
    let h = half.to_str().unwrap();
    let page = dir.path().join("p.html");
    let glb = dir.path().join("p.glb");
    for args in [
        vec![
            "view",
            "--dataset",
            r,
            "--piece",
            "p1",
            "--motion",
            h,
            "--out",
            page.to_str().unwrap(),
        ],
        vec![
            "export",
            "gltf",
            "--dataset",
            r,
            "--piece",
            "p1",
            "--motion",
            h,
            "--out",
            glb.to_str().unwrap(),
        ],
        vec![
            "metrics",
            "f1",
            "--dataset",
            r,
            "--motion",
            h,
            "--split",
            "train",
        ],
    ] {
        assert_fails(
            &tipiano(&args),
            1,
            &[
                "half/p1.parquet",
                &format!("{n} frames, but metadata.csv says {}", whole.n_frames()),
            ],
        );
    }
    assert!(!page.exists() && !glb.exists());
    // No truth fingering: view says so, as `annot frames` does.
    std::fs::remove_file(dataset.fingering_path()).unwrap();
    let args = [
        "view",
        "--dataset",
        r,
        "--piece",
        "p1",
        "--fingering",
        "truth",
        "--out",
        page.to_str().unwrap(),
    ];
    assert_fails(&tipiano(&args), 1, &["no `truth` fingering"]);
    // Motion in millimetres: the glTF export warns as the page does.
    let mm = dir.path().join("mm");
    let scaled = |h: Hand| {
        (0..whole.n_frames())
            .flat_map(|t| {
                whole
                    .frame(h, t)
                    .iter()
                    .map(|p| *p * 1000.0)
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let in_mm = data_schema::tables::motion::Motion::new(
        whole.joints().to_vec(),
        scaled(Hand::Left),
        scaled(Hand::Right),
    )
    .unwrap();
    data_schema::tables::motion::write(&mm.join("p1.parquet"), &in_mm).unwrap();
    let out = tipiano(&[
        "export",
        "gltf",
        "--dataset",
        r,
        "--piece",
        "p1",
        "--motion",
        mm.to_str().unwrap(),
        "--out",
        glb.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("is the motion in millimetres?"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn a_hand_with_no_notes_has_no_scores_rather_than_zeros() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("right.mid");
    std::fs::write(&file, midi(&[("Right Hand", line(67, 8, 0))])).unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    json(&tipiano(&[
        "synth",
        "--midi",
        file.to_str().unwrap(),
        "--stage",
        "1",
        "--out",
        o,
        "--json",
    ]));
    let scored = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        o,
        "--motion",
        "synthesized",
        "--json",
    ]);
    let report = json(&scored);
    let left = &report["summary"]["left"];
    assert!(
        left["precision"].is_null() && left["recall"].is_null() && left["f1"].is_null(),
        "{left}"
    );
    assert!(report["summary"]["right"]["f1"].as_f64().unwrap() > 0.9);
    let text = stdout(&tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        o,
        "--motion",
        "synthesized",
    ]));
    let left_line = text
        .lines()
        .find(|l| l.split_whitespace().next() == Some("left"))
        .unwrap();
    assert!(
        left_line.contains("–") && !left_line.contains("0.000"),
        "{text}"
    );
}

/// Runs `tipiano args…` with `dir` read-only to it, as a lab's shared copy is: a read-only
/// bind mount in a mount namespace of its own (a root user could write a folder whose mode
/// says read-only).
fn read_only(dir: &Path, args: &[&str]) -> Output {
    Command::new("unshare")
        .args([
            "-rm",
            "sh",
            "-c",
            "mount --bind -o ro \"$0\" \"$0\" && exec \"$@\"",
        ])
        .arg(dir)
        .arg(env!("CARGO_BIN_EXE_tipiano"))
        .args(args)
        .output()
        .expect("unshare runs")
}

#[test]
fn a_read_only_dataset_is_read_without_writing_and_readers_do_not_lock_each_other_out() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sim");
    let r = root.to_str().unwrap();
    for args in [
        vec![
            "corpus", "generate", "--out", r, "--pieces", "3", "--seed", "3",
        ],
        vec!["annot", "extract", "--dataset", r],
        vec!["split", "--dataset", r, "--ratios", "1/1/1"],
        vec!["prior", "build", "--dataset", r],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    // A review applied, so that the log and the table must be read together.
    let queue = dir.path().join("r1.csv");
    let q = queue.to_str().unwrap();
    assert!(
        tipiano(&["annot", "queue", "--dataset", r, "--out", q, "--max", "5"])
            .status
            .success()
    );
    crate::common::accept_blank_rows(&queue);
    let apply = ["annot", "apply", q, "--dataset", r, "--reviewer", "kim"];
    assert!(tipiano(&apply).status.success());
    assert!(
        root.join("audit.jsonl").is_file(),
        "the review was recorded"
    );
    // A prior build stopped after its commit: its pair waits in .tipiano-commit/.
    let commit = root.join(".tipiano-commit");
    std::fs::create_dir(&commit).unwrap();
    for name in ["prior.parquet", "prior.json"] {
        std::fs::copy(root.join(name), commit.join(name)).unwrap();
    }
    let before = snapshot(&root);
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let second = elsewhere.join("r2.csv");
    let check = [&apply[..], &["--check"]].concat();
    for args in [
        vec!["annot", "status", "--dataset", r],
        check.clone(),
        vec!["dataset", "check", r],
        vec!["prior", "show", "--dataset", r],
        vec![
            "annot",
            "queue",
            "--dataset",
            r,
            "--out",
            second.to_str().unwrap(),
            "--pass",
            "r2",
            "--max",
            "3",
        ],
    ] {
        let out = read_only(&root, &args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        if args[0] == "prior" || args[0] == "dataset" {
            assert!(
                stdout(&out).contains(".tipiano-commit"),
                "{args:?} says where it read: {}",
                stdout(&out)
            );
        }
        if args[1] == "queue" {
            assert!(
                stdout(&out).contains("cannot be written by this user"),
                "{}",
                stdout(&out)
            );
        }
    }
    assert!(second.is_file(), "the review file went elsewhere");
    assert_eq!(
        snapshot(&root),
        before,
        "nothing in the read-only dataset changed"
    );
    // A writer on it says why it cannot.
    let out = read_only(&root, &apply);
    assert_fails(&out, 1, &["cannot be written by this user", "annot apply"]);
}

#[test]
fn an_installed_binary_runs_every_stage_without_its_checkout() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let tipiano_copy = bin.join("tipiano");
    std::fs::copy(env!("CARGO_BIN_EXE_tipiano"), &tipiano_copy).unwrap();
    // Nothing in the binary points back at the checkout's models.
    let checkout = env!("CARGO_MANIFEST_DIR");
    let bytes = std::fs::read(&tipiano_copy).unwrap();
    for path in [
        format!("{checkout}/models"),
        format!("{checkout}/synth/../models"),
    ] {
        assert!(
            !bytes.windows(path.len()).any(|w| w == path.as_bytes()),
            "{path}"
        );
    }
    let file = dir.path().join("tune.mid");
    std::fs::write(
        &file,
        midi(&[
            ("Right Hand", line(72, 8, 0)),
            ("Left Hand", line(48, 8, 0)),
        ]),
    )
    .unwrap();
    let run = |args: &[&str]| {
        Command::new(&tipiano_copy)
            .args(args)
            .current_dir(&bin)
            .env_remove(onnx::store::ENV)
            .env("HOME", dir.path())
            .output()
            .unwrap()
    };
    let out = dir.path().join("out");
    let report = json(&run(&[
        "synth",
        "--midi",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]));
    let rows: Vec<&str> = report["synth"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["method"].as_str().unwrap())
        .collect();
    assert_eq!(rows.last(), Some(&"Stage 4.4"), "{rows:?}");
    assert_eq!(report["synth"]["models"], onnx::store::BUILT_IN);
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("dataset.json")).unwrap()).unwrap();
    let models = &info["provenance"]["models"];
    assert_eq!(models["built_in"], true, "{models}");
    let hashes = models["sha256"].as_object().unwrap();
    assert_eq!(hashes.len(), onnx::store::NETWORKS.len(), "{models}");
    assert!(
        !info.to_string().contains(checkout),
        "no path of the build machine: {info}"
    );
    let version = stdout(&run(&["--version"]));
    for (name, hash) in hashes {
        assert!(
            version.contains(name) && version.contains(hash.as_str().unwrap()),
            "{version}"
        );
    }
}

#[test]
fn messages_say_what_is_wrong_and_who_holds_what() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = d.join("tune.mid");
    let mut right = line(72, 8, 0);
    right.push(n(2400, 0, 80)); // a note of zero length
    std::fs::write(&file, midi(&[("RH", right)])).unwrap();
    let f = file.to_str().unwrap();
    // Another command writing the same --out: refused before the work, naming it.
    let out = d.join("out");
    let held = data_schema::durable::output::claim(
        &out,
        data_schema::durable::output::Output::Dataset,
        false,
        "tipiano synth --midi",
    )
    .unwrap();
    let started = Instant::now();
    assert_fails(
        &tipiano(&[
            "synth",
            "--midi",
            f,
            "--stage",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]),
        1,
        &[
            "`tipiano synth --midi` (process",
            "is writing this folder now",
        ],
    );
    assert!(started.elapsed() < Duration::from_secs(30));
    drop(held);
    // Trailing padding after the last track is read past and said; each reason named.
    let mut padded = std::fs::read(&file).unwrap();
    padded.extend([0u8; 5]);
    std::fs::write(&file, &padded).unwrap();
    let run = tipiano(&[
        "synth",
        "--midi",
        f,
        "--stage",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let text = stdout(&run);
    assert!(text.contains("1 notes of zero length, left out"), "{text}");
    assert!(
        text.contains("5 bytes after the file's last track"),
        "{text}"
    );
    // `RH` names the right hand.
    assert!(text.contains("hands: 8 from the tracks' names"), "{text}");
    // A dataset without captured motion: say so, and which motion it has.
    let o = out.to_str().unwrap();
    let page = d.join("p.html");
    assert_fails(
        &tipiano(&[
            "view",
            "--dataset",
            o,
            "--piece",
            "tune",
            "--out",
            page.to_str().unwrap(),
        ]),
        1,
        &[
            "no captured motion of piece tune",
            "synthesized motion of the piece",
            "--motion",
        ],
    );
    // A fingering CSV saved by a spreadsheet of another locale, with a .CSV extension; a note
    // fingered twice is said to be.
    let csv = d.join("FINGERS.CSV");
    let mut rows = String::from("onset_s;pitch;finger\n");
    for (i, p) in [72, 74, 76, 77, 79, 81, 83, 84].into_iter().enumerate() {
        rows.push_str(&format!(
            "{};{p};{}\n",
            format!("{}", 0.25 * i as f64).replace('.', ","),
            6 + i % 5
        ));
    }
    std::fs::write(&csv, &rows).unwrap();
    let fingered = d.join("fingered");
    let with = |csv: &Path, out: &Path| {
        tipiano(&[
            "synth",
            "--midi",
            f,
            "--fingering",
            csv.to_str().unwrap(),
            "--stage",
            "1",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let ok = with(&csv, &fingered);
    assert!(ok.status.success(), "{}", stderr(&ok));
    rows.push_str("0,25;74;7\n");
    std::fs::write(&csv, &rows).unwrap();
    assert_fails(
        &with(&csv, &d.join("twice")),
        1,
        &["FINGERS.CSV", "line 10", "D5 at 0.250 s twice"],
    );
    // A prior and a description of different builds in --models: the user's files are named.
    let models = d.join("models");
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("models"),
        &models,
    );
    let json_path = models.join("prior.json");
    let mut description: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json_path).unwrap()).unwrap();
    description["table"] = "fnv1a64:0000000000000000".into();
    std::fs::write(&json_path, description.to_string()).unwrap();
    let run = tipiano(&[
        "synth",
        "--midi",
        f,
        "--models",
        models.to_str().unwrap(),
        "--stage",
        "2",
        "--out",
        d.join("m").to_str().unwrap(),
    ]);
    assert_fails(&run, 1, &[json_path.to_str().unwrap(), "different builds"]);
    assert!(
        !stderr(&run).contains(".tipiano-staging"),
        "{}",
        stderr(&run)
    );
    // `--help` names the stages synth and demo run.
    let help = stdout(&tipiano(&["--help"]));
    assert!(
        help.contains("Stage 4") && !help.contains("Stage 1, statistical"),
        "{help}"
    );
}

#[test]
fn tables_written_by_pandas_with_other_types_are_read() {
    let Some(python) = python_with(&["pandas", "pyarrow"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("d");
    write_tiny_dataset(&root);
    // A categorical piece id (a dictionary of strings) and narrow integer columns.
    let script = "import sys, pandas as pd\n\
        p = sys.argv[1]\n\
        df = pd.read_parquet(p)\n\
        df['piece_id'] = df['piece_id'].astype('category')\n\
        df['note_id'] = df['note_id'].astype('uint16')\n\
        df['pitch'] = df['pitch'].astype('int16')\n\
        df.to_parquet(p)\n";
    let out = Command::new(&python)
        .args(["-c", script])
        .arg(root.join("notes.parquet"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let check = tipiano(&["dataset", "check", root.to_str().unwrap()]);
    assert!(check.status.success(), "{}", stderr(&check));
}
