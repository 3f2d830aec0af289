//! `tipiano corpus generate`: a complete, valid, reproducible dataset whose truth is physically
//! plausible and whose captured motion is degraded the way markerless capture is.

use crate::common::{assert_fails, files_under, stderr, stdout, tipiano};
use data_schema::dataset::Dataset;
use data_schema::keyboard::Keyboard;
use data_schema::tables::boundaries;
use data_schema::tables::metadata;
use data_schema::tables::motion;
use data_schema::{Finger, Hand, Joint, Segment};
use std::path::{Path, PathBuf};

fn generate(out: &Path, extra: &[&str]) -> std::process::Output {
    let seed = if extra.contains(&"--seed") {
        vec![]
    } else {
        vec!["--seed", "7"]
    };
    let mut args = vec![
        "corpus",
        "generate",
        "--out",
        out.to_str().unwrap(),
        "--pieces",
        "3",
    ];
    args.extend_from_slice(&seed);
    args.extend_from_slice(extra);
    tipiano(&args)
}

#[test]
fn same_seed_same_bytes_and_the_dataset_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let out = generate(&a, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("pieces    3"), "{}", stdout(&out));
    assert!(generate(&b, &[]).status.success());
    let files = files_under(&a);
    assert_eq!(files, files_under(&b));
    // 88 meshes, 3 MIDI, 3 + 3 motion files, 5 tables and dataset.json.
    assert_eq!(files.len(), 88 + 3 + 6 + 5, "{files:?}");
    for f in &files {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{} differs",
            f.display()
        );
    }
    let check = tipiano(&["dataset", "check", a.to_str().unwrap(), "--json"]);
    assert!(check.status.success(), "{}", stderr(&check));
    let report: serde_json::Value = serde_json::from_slice(&check.stdout).unwrap();
    assert_eq!(report["truth_pieces"], 3);
    assert_eq!(report["midi_pieces"], 3);
    // Ground truth stays apart from the annotation tables, which extraction rewrites.
    assert_eq!(report["truth_fingered_notes"], report["notes"]);
    assert!(report["fingered_notes"].is_null());
    assert!(
        report["truth_gestures"].as_u64().unwrap() >= 6,
        "every hand has a gesture: {report}"
    );

    let other = dir.path().join("c");
    assert!(generate(&other, &["--seed", "8"]).status.success());
    assert_ne!(
        std::fs::read(a.join("notes.parquet")).unwrap(),
        std::fs::read(other.join("notes.parquet")).unwrap()
    );
}

#[test]
fn truth_is_plausible_motion_and_capture_degrades_contact_f1() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("d");
    assert!(generate(&root, &[]).status.success());
    let dataset = Dataset::open(&root).unwrap();
    let fps = dataset.info().fps;
    let keyboard = Keyboard::standard();
    let white_bottom = keyboard.key(data_schema::Key::C4).pressed_z();
    for piece in metadata::read(&dataset.metadata_path(), fps).unwrap() {
        let truth = motion::read(&dataset.truth_path(&piece.piece_id)).unwrap();
        assert_eq!(truth.n_frames(), piece.n_frames as usize);
        let dt = 1.0 / fps.fps() as f32;
        for hand in Hand::BOTH {
            let at = |f: usize, j: Joint| truth.position(hand, f, j).unwrap();
            // Bone lengths never change.
            for finger in Finger::ALL {
                let chain = [Segment::Mcp, Segment::Pip, Segment::Dip, Segment::Tip]
                    .map(|s| Joint::of(finger, s));
                for pair in chain
                    .windows(2)
                    .chain(std::iter::once(&[Joint::WRIST, chain[0]][..]))
                {
                    let first = at(0, pair[0]).distance(at(0, pair[1]));
                    for f in (0..truth.n_frames()).step_by(97) {
                        let d = at(f, pair[0]).distance(at(f, pair[1]));
                        assert!(
                            (d - first).abs() < 2e-5,
                            "{hand:?} {finger:?} bone changes: {first} → {d} at frame {f}"
                        );
                    }
                }
            }
            let (mut speeds, mut accels) = (Vec::new(), Vec::new());
            for f in 1..truth.n_frames() - 1 {
                for tip in Joint::fingertips() {
                    let p = at(f, tip);
                    // Never below the key bottom (white keys are the lowest surface there is).
                    assert!(
                        p.z >= white_bottom + 0.003,
                        "{hand:?} {tip:?} at {p} (frame {f})"
                    );
                    speeds.push(((at(f + 1, tip) - p) / dt).length());
                    accels.push(((at(f + 1, tip) - 2.0 * p + at(f - 1, tip)) / (dt * dt)).length());
                }
            }
            // Human ranges: fingertips rarely above 3 m/s (leaps from one register to another),
            // never above the performer's 4.8 m/s (`metrics validity` calls 5 m/s implausible);
            // the same for accelerations with 150 and 600 m/s².
            for (what, values, typical, peak) in [
                ("speed", &mut speeds, 3.0, 4.85),
                ("acceleration", &mut accels, 150.0, 600.0),
            ] {
                values.sort_by(f32::total_cmp);
                let p999 = values[values.len() * 999 / 1000];
                let max = values[values.len() - 1];
                assert!(
                    p999 < typical && max < peak,
                    "{hand:?} {what}: 99.9th percentile {p999}, max {max}"
                );
            }
        }
    }
    let gestures = boundaries::read(&dataset.truth_boundaries_path()).unwrap();
    assert!(gestures.iter().all(|g| g.lifted_s > g.placed_s));

    let f1 = |motion: &str| -> f64 {
        let out = tipiano(&[
            "metrics",
            "f1",
            "--dataset",
            root.to_str().unwrap(),
            "--motion",
            motion,
            "--json",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["summary"]["both"]["f1"].as_f64().unwrap()
    };
    let (truth, captured) = (f1("truth"), f1("captured"));
    assert!(truth > 0.98, "truth F1 {truth}");
    assert!(
        (0.55..0.9).contains(&captured),
        "captured F1 {captured} (the full corpus is calibrated to 0.74)"
    );
}

#[test]
fn without_noise_the_captured_motion_is_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let (clean, noisy) = (dir.path().join("clean"), dir.path().join("noisy"));
    let out = generate(&clean, &["--noise", "none"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(generate(&noisy, &[]).status.success());
    let (clean, noisy) = (
        Dataset::open(&clean).unwrap(),
        Dataset::open(&noisy).unwrap(),
    );
    let fps = clean.info().fps;
    for piece in metadata::read(&clean.metadata_path(), fps).unwrap() {
        let id = &piece.piece_id;
        let truth = motion::read(&clean.truth_path(id)).unwrap();
        let captured = motion::read(&clean.motion_path(id)).unwrap();
        // The same seed with the default noise: the same performance, another capture of it.
        let noisy_truth = motion::read(&noisy.truth_path(id)).unwrap();
        let noisy_captured = motion::read(&noisy.motion_path(id)).unwrap();
        for hand in Hand::BOTH {
            assert_eq!(
                captured.positions(hand),
                truth.positions(hand),
                "{id} {hand:?}"
            );
            assert_eq!(
                noisy_truth.positions(hand),
                truth.positions(hand),
                "{id} {hand:?}"
            );
            let moved = (noisy_captured.positions(hand).iter())
                .zip(truth.positions(hand))
                .filter(|(c, t)| c.distance(**t) > 1e-4)
                .count();
            assert!(
                moved * 2 > truth.positions(hand).len(),
                "{id} {hand:?}: the default noise moved {moved} of {} joint-frames",
                truth.positions(hand).len()
            );
        }
    }
}

#[test]
fn refuses_a_non_empty_folder_and_a_bad_noise_file() {
    let dir = tempfile::tempdir().unwrap();
    let busy = dir.path().join("busy");
    std::fs::create_dir(&busy).unwrap();
    std::fs::write(busy.join("reviewed.csv"), "precious").unwrap();
    let out = generate(&busy, &[]);
    assert_fails(&out, 1, &["not empty"]);
    assert_eq!(files_under(&busy), vec![PathBuf::from("reviewed.csv")]);

    let noise = dir.path().join("noise.json");
    std::fs::write(
        &noise,
        r#"{"jitter_mm": 1.0, "vertical": {"sd_mm": 1, "time_constant_s": 0}}"#,
    )
    .unwrap();
    let out = generate(
        &dir.path().join("new"),
        &["--noise", noise.to_str().unwrap()],
    );
    assert_fails(&out, 1, &["noise.json"]);
    assert!(
        !dir.path().join("new").exists(),
        "nothing written after a bad noise file"
    );
    // No staging folder is left behind either.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}
