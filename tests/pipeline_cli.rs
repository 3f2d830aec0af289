//! The first end-to-end loop: `split`, `prior build` / `show`, `synth --stage 1`, `demo`.

use crate::common::{assert_fails, files_under, stderr, stdout, tipiano};
use data_schema::dataset::Dataset;
use data_schema::tables::motion;
use data_schema::tables::prior::{self, Basis};
use data_schema::tables::splits::{self, Split};
use std::path::{Path, PathBuf};

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// An 8-piece corpus, extracted and split.
fn prepared(dir: &Path) -> PathBuf {
    let root = dir.join("sim");
    let r = root.to_str().unwrap();
    for args in [
        vec![
            "corpus", "generate", "--out", r, "--pieces", "8", "--seed", "5",
        ],
        vec!["annot", "extract", "--dataset", r],
        vec!["split", "--dataset", r],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    root
}

#[test]
fn split_is_deterministic_and_never_replaced_silently() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let r = root.to_str().unwrap();
    let dataset = Dataset::open(&root).unwrap();
    let first = std::fs::read(dataset.splits_path()).unwrap();
    let again = tipiano(&["split", "--dataset", r]);
    assert_fails(&again, 1, &["already exists"]);
    let forced = json(&tipiano(&["split", "--dataset", r, "--force", "--json"]));
    assert_eq!(
        std::fs::read(dataset.splits_path()).unwrap(),
        first,
        "same seed, same file"
    );
    // 96/28/27 as proportions of 8 pieces.
    assert_eq!(forced["split"]["counts"], serde_json::json!([5, 2, 1]));
    let other = json(&tipiano(&[
        "split",
        "--dataset",
        r,
        "--force",
        "--seed",
        "9",
        "--ratios",
        "0.5/0.25/0.25",
        "--json",
    ]));
    assert_eq!(other["split"]["counts"], serde_json::json!([4, 2, 2]));
    // An 8-piece corpus has one piece of most levels: which split lacks what is said.
    let gaps = other["split"]["gaps"].as_array().unwrap();
    assert!(!gaps.is_empty());
    assert!(
        gaps.iter()
            .all(|g| g["why"].as_str().unwrap().starts_with("only ")),
        "{gaps:?}"
    );
    let bad = tipiano(&["split", "--dataset", r, "--force", "--ratios", "1/2"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn the_prior_reads_training_pieces_only_and_stage_1_beats_the_capture() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let r = root.to_str().unwrap();
    let dataset = Dataset::open(&root).unwrap();
    let assignment = splits::read(&dataset.splits_path()).unwrap();
    let train: Vec<String> = assignment
        .iter()
        .filter(|(_, s)| *s == Split::Train)
        .map(|(p, _)| p.to_string())
        .collect();

    let built = json(&tipiano(&["prior", "build", "--dataset", r, "--json"]));
    assert_eq!(built["info"]["pieces"], serde_json::json!(train));
    assert_eq!(built["info"]["leakage"], false);
    let entries = prior::read(&dataset.prior_path()).unwrap();
    assert_eq!(entries.len(), 880);
    let measured = entries
        .iter()
        .filter(|e| e.basis == Basis::Measured)
        .count();
    assert_eq!(built["measured"].as_u64().unwrap() as usize, measured);
    assert!(measured > 100 && measured < 880, "{measured}");
    assert!(
        entries
            .iter()
            .filter(|e| e.basis == Basis::Measured)
            .all(|e| e.n >= 10)
    );
    // Medians of well-measured white-key entries lie on their key, pressed below the top
    // (all but a few: the rule-based fingering behind them is ~97 % right).
    let keyboard = data_schema::keyboard::Keyboard::standard();
    let white: Vec<_> = entries
        .iter()
        .filter(|e| e.basis == Basis::Measured && !e.key.is_black() && e.n >= 100)
        .collect();
    let on_key = white
        .iter()
        .filter(|e| {
            (e.median().y - keyboard.key(e.key).centre_y()).abs() < 0.012 && e.median().z < 0.0
        })
        .count();
    assert!(
        white.len() > 50 && on_key * 10 >= white.len() * 9,
        "{on_key} of {}",
        white.len()
    );
    let leaky = json(&tipiano(&[
        "prior",
        "build",
        "--dataset",
        r,
        "--allow-leakage",
        "--json",
    ]));
    assert_eq!(leaky["info"]["pieces"].as_array().unwrap().len(), 8);
    json(&tipiano(&["prior", "build", "--dataset", r, "--json"]));
    let heatmap = dir.path().join("prior.svg");
    let h = heatmap.to_str().unwrap();
    let shown = json(&tipiano(&[
        "prior",
        "show",
        "--dataset",
        r,
        "--svg",
        h,
        "--json",
    ]));
    assert_eq!(shown["svg"].as_str(), Some(h));
    let svg = std::fs::read_to_string(&heatmap).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<rect x").count() == 4 * 5 * 88);
    // Read by people: every C named along the keyboard of each panel, legends in mm and frames.
    for c in 1..=8 {
        assert_eq!(svg.matches(&format!(">C{c}</text>")).count(), 4, "C{c}");
    }
    for label in [">5 mm<", ">20 mm<", ">100<", "frames (log scale)"] {
        assert!(svg.contains(label), "{label}");
    }

    let out_dir = dir.path().join("stage1");
    let synth = json(&tipiano(&[
        "synth",
        "--dataset",
        r,
        "--stage",
        "1",
        "--split",
        "test",
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]));
    let rows = synth["rows"].as_array().unwrap();
    let (captured, stage1) = (&rows[0]["f1"], &rows[1]["f1"]);
    assert!(
        stage1["f1"].as_f64().unwrap() > captured["f1"].as_f64().unwrap(),
        "{rows:?}"
    );
    assert!(stage1["recall"].as_f64().unwrap() >= 0.99, "{rows:?}");
    // The captured motion has 21 joints: MPJPE and skeleton validity; Stage 1 has tips only.
    let (captured_pose, stage1_pose) = (&rows[0]["vs_reference"], &rows[1]["vs_reference"]);
    let hands =
        |figure: &serde_json::Value| ["left", "right", "both"].map(|h| figure[h].as_f64().unwrap());
    let [left, right, both] = hands(&captured_pose["mpjpe_mm"]);
    assert!((5.0..15.0).contains(&both), "{captured_pose}");
    // Each hand's figure is its own, and both hands' is their pooled mean, between them.
    assert!(
        left != right && left.min(right) <= both && both <= left.max(right),
        "{captured_pose}"
    );
    for row in &rows[..2] {
        let [l, r, b] = ["f1_left", "f1_right", "f1"].map(|k| row[k]["recall"].as_f64().unwrap());
        assert!(l.min(r) <= b && b <= l.max(r), "{row}");
    }
    let skeleton = &captured_pose["skeleton"];
    assert!(
        skeleton["breaking_share"]["both"].as_f64().unwrap()
            > 10.0
                * skeleton["reference_breaking_share"]["both"]
                    .as_f64()
                    .unwrap(),
        "{skeleton}"
    );
    assert!(
        stage1_pose["mpjpe_mm"]["both"].is_null()
            && stage1_pose["mpjpe_mm"]["left"].is_null()
            && stage1_pose["skeleton"].is_null()
    );
    // One test piece: a t-test over pieces is undefined, and says so.
    assert_eq!(rows[1]["per_piece"]["f1"]["n"], 1);
    assert!(rows[0]["vs_baseline"]["tests"]["f1"].is_null() && rows[1]["vs_baseline"].is_null());
    // Piece by piece over the training split: the per-piece F1 that `metrics f1 --per-piece`
    // writes, summarised, and the captured motion's paired t-test against Stage 1
    // recomputed here from those files.
    let train_dir = dir.path().join("stage1-train");
    let t = train_dir.to_str().unwrap();
    let train = json(&tipiano(&[
        "synth",
        "--dataset",
        r,
        "--stage",
        "1",
        "--split",
        "train",
        "--out",
        t,
        "--json",
    ]));
    let rows = train["rows"].as_array().unwrap();
    let per_piece_f1 = |motion: &str, name: &str| -> Vec<f64> {
        let csv = dir.path().join(name);
        let out = tipiano(&[
            "metrics",
            "f1",
            "--dataset",
            r,
            "--split",
            "train",
            "--motion",
            motion,
            "--per-piece",
            csv.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let mut reader = csv::Reader::from_path(&csv).unwrap();
        reader
            .records()
            .map(|r| r.unwrap()[5].parse().unwrap())
            .collect()
    };
    let (a, b) = (per_piece_f1("captured", "a.csv"), per_piece_f1(t, "b.csv"));
    assert!(a.len() >= 3, "{} training pieces", a.len());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let summary = &rows[0]["per_piece"]["f1"];
    assert_eq!(summary["n"], a.len());
    assert!(
        (summary["mean"].as_f64().unwrap() - mean(&a)).abs() < 1e-5,
        "{summary}"
    );
    let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    let sd = (d.iter().map(|v| (v - mean(&d)).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
    let t_value = mean(&d) / (sd / (d.len() as f64).sqrt());
    let test = &rows[0]["vs_baseline"]["tests"]["f1"];
    assert_eq!(rows[0]["vs_baseline"]["against"], "Stage 1");
    assert!(
        (test["t"].as_f64().unwrap() - t_value).abs() < 1e-3 * t_value.abs(),
        "{test} against t = {t_value}"
    );
    assert!(test["p_value"].as_f64().unwrap() < 0.05, "{test}");
    // Fingertips only, and human-paced: speeds bounded as the truth's are.
    let test_piece = &assignment
        .iter()
        .find(|(_, s)| *s == Split::Test)
        .unwrap()
        .0;
    let m = motion::read(&out_dir.join(format!("{test_piece}.parquet"))).unwrap();
    assert_eq!(m.joints().len(), 5);
    let fps = dataset.info().fps.fps() as f32;
    let mut speeds: Vec<f32> = Vec::new();
    for hand in data_schema::Hand::BOTH {
        for slot in 0..5 {
            for f in 1..m.n_frames() {
                speeds.push(m.frame(hand, f)[slot].distance(m.frame(hand, f - 1)[slot]) * fps);
            }
        }
    }
    speeds.sort_by(f32::total_cmp);
    let p999 = speeds[speeds.len() * 999 / 1000];
    assert!(
        p999 < 4.0 && speeds[speeds.len() - 1] < 15.0,
        "p99.9 {p999} m/s, max {}",
        speeds[speeds.len() - 1]
    );
    // `metrics pose` reads it; joints it lacks are reported as absent, not zero.
    let pose = json(&tipiano(&[
        "metrics",
        "pose",
        "--dataset",
        r,
        "--split",
        "test",
        "--motion",
        out_dir.to_str().unwrap(),
        "--json",
    ]));
    assert!(pose["tip_mm"]["both"].as_f64().unwrap() > 0.0);
    assert!(pose["wrist_mm"]["both"].is_null(), "{pose}");
}

#[test]
fn the_prior_refuses_to_build_without_a_split() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sim");
    let r = root.to_str().unwrap();
    assert!(
        tipiano(&["corpus", "generate", "--out", r, "--pieces", "3"])
            .status
            .success()
    );
    let out = tipiano(&["prior", "build", "--dataset", r]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("splits.csv") && stderr(&out).contains("tipiano split"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn the_demo_runs_the_whole_loop_and_prints_computed_rows() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("demo");
    let out = tipiano(&["demo", "--out", out_dir.to_str().unwrap(), "--pieces", "6"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    for expected in [
        "[6/6] scoring",
        "captured motion",
        "Stage 1",
        "entries n ≥ 10",
        "735 / 880",
    ] {
        assert!(text.contains(expected), "missing `{expected}`:\n{text}");
    }
    let check = tipiano(&["dataset", "check", out_dir.to_str().unwrap()]);
    assert!(check.status.success(), "{}", stderr(&check));
    let again = tipiano(&["demo", "--out", out_dir.to_str().unwrap(), "--pieces", "6"]);
    assert_eq!(again.status.code(), Some(1));
    // Same inputs, same bytes: every file of a second run into another folder.
    let second = dir.path().join("demo2");
    assert!(
        tipiano(&["demo", "--out", second.to_str().unwrap(), "--pieces", "6"])
            .status
            .success()
    );
    let files = files_under(&out_dir);
    assert_eq!(files, files_under(&second));
    assert!(files.iter().any(|f| f.starts_with("stage1")) && files.len() > 100);
    for f in &files {
        assert!(
            std::fs::read(out_dir.join(f)).unwrap() == std::fs::read(second.join(f)).unwrap(),
            "{} differs between two runs",
            f.display()
        );
    }
}
