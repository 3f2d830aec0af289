//! `tipiano metrics` end to end, on a one-piece dataset whose fingertips are placed by hand so
//! that every count is known.

use crate::common::{assert_fails, stderr, stdout, tipiano};
use data_schema::PieceId;
use data_schema::dataset::{DataSource, Dataset, DatasetInfo};
use data_schema::keyboard::Keyboard;
use data_schema::tables::fingering::{self, NoteFingering};
use data_schema::tables::metadata::{self, Difficulty, Period, PieceMeta};
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::notes::{self, Note};
use data_schema::units::FrameRate;
use data_schema::{Finger, FingeringCode, Hand, Joint, Key};
use glam::{Vec2, Vec3};
use std::path::Path;

const N_FRAMES: usize = 60;

fn key(name: &str) -> Key {
    name.parse().unwrap()
}

/// A fingertip resting high above the keys, pressing nothing.
const HOVER: f32 = 0.03;

/// One piece, 60 frames at 59.94 fps. Notes: C4 (right thumb) 0.2–0.6 s = frames 12..36;
/// E2 (left pinky) 0.3–0.5 s = frames 18..30.
/// Motion: the right thumb presses C4 from frame 15 to 35 (21 frames): 21 TP, 3 FN.
/// The left pinky presses D2 instead of E2 during frames 18..30: 12 FP, 12 FN.
/// So, key matching: TP 21, FP 12, FN 15.
fn write_dataset(dir: &Path, motion_of: impl Fn(Hand, Finger, usize) -> Vec3) -> Dataset {
    let fps = FrameRate::FURELISE;
    let dataset = Dataset::create(
        dir,
        DatasetInfo::new("metrics-fixture", fps, DataSource::Simulated),
    )
    .unwrap();
    let piece = PieceId::new("p1").unwrap();
    let duration = fps.time_of(N_FRAMES as u32) - 1e-4;
    metadata::write(
        &dataset.metadata_path(),
        &[PieceMeta {
            piece_id: piece.clone(),
            title: "Fixture".into(),
            composer: "Nobody".into(),
            period: Period::Classical,
            difficulty: Difficulty::new(2).unwrap(),
            pianist_id: "p".into(),
            duration_s: duration,
            n_frames: N_FRAMES as u32,
        }],
    )
    .unwrap();
    let note = |id: u32, name: &str, onset: f64, offset: f64, hand: Hand| Note {
        piece_id: piece.clone(),
        note_id: id,
        onset_s: onset,
        offset_s: offset,
        key: key(name),
        velocity: 60,
        hand: Some(hand),
    };
    notes::write(
        &dataset.notes_path(),
        &[
            note(0, "C4", 0.2, 0.6, Hand::Right),
            note(1, "E2", 0.3, 0.5, Hand::Left),
        ],
    )
    .unwrap();
    let fingered = |id: u32, hand: Hand, finger: Finger| {
        NoteFingering::truth(piece.clone(), id, FingeringCode::of(hand, finger))
    };
    fingering::write(
        &dataset.fingering_path(),
        &[
            fingered(0, Hand::Right, Finger::Thumb),
            fingered(1, Hand::Left, Finger::Pinky),
        ],
    )
    .unwrap();
    let joints: Vec<Joint> = Joint::all().collect();
    let motion_of = &motion_of;
    let hand_motion = |hand: Hand| -> Vec<Vec3> {
        (0..N_FRAMES)
            .flat_map(|f| {
                joints.iter().map(move |j| match j.part() {
                    Some((finger, _)) if j.is_tip() => motion_of(hand, finger, f),
                    _ => Vec3::new(0.2, 0.3 + 0.5 * hand.index() as f32, 0.08),
                })
            })
            .collect()
    };
    let m = Motion::new(
        joints.clone(),
        hand_motion(Hand::Left),
        hand_motion(Hand::Right),
    )
    .unwrap();
    motion::write(&dataset.motion_path(&piece), &m).unwrap();
    dataset
}

fn over(name: &str, z: f32) -> Vec3 {
    let kb = Keyboard::standard();
    Vec2::new(0.12, kb.key(key(name)).centre_y()).extend(z)
}

fn fixture_motion(hand: Hand, finger: Finger, f: usize) -> Vec3 {
    match (hand, finger) {
        (Hand::Right, Finger::Thumb) if (15..36).contains(&f) => over("C4", -0.006),
        (Hand::Right, Finger::Thumb) => over("C4", HOVER),
        (Hand::Left, Finger::Pinky) if (18..30).contains(&f) => over("D2", -0.006),
        (Hand::Left, Finger::Pinky) => over("E2", HOVER),
        // The other fingers hover over neighbouring keys; exactly at the white threshold counts as up.
        (Hand::Right, Finger::Index) => over("D4", -0.00119),
        _ => over("G5", HOVER),
    }
}

fn f1_json(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "metrics",
        "f1",
        "--dataset",
        dir.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = tipiano(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_str(&stdout(&out)).unwrap()
}

/// TP (detected), FP, FN of a JSON tally; a missing count panics.
fn counts(tally: &serde_json::Value) -> (u64, u64, u64) {
    let n = |k: &str| {
        tally[k]
            .as_u64()
            .unwrap_or_else(|| panic!("no `{k}` in {tally}"))
    };
    (n("tp_detected"), n("fp"), n("fn_"))
}

#[test]
fn frame_level_counts_match_the_hand_placed_fingertips() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), fixture_motion);
    let v = f1_json(dir.path(), &[]);
    let both = &v["summary"]["both"];
    assert_eq!(counts(&both["tally"]), (21, 12, 15), "{v}");
    assert!((both["precision"].as_f64().unwrap() - 21.0 / 33.0).abs() < 1e-9);
    assert!((both["recall"].as_f64().unwrap() - 21.0 / 36.0).abs() < 1e-9);
    assert_eq!(counts(&v["summary"]["right"]["tally"]), (21, 0, 3));
    assert_eq!(counts(&v["summary"]["left"]["tally"]), (0, 12, 12));
}

#[test]
fn note_level_and_key_finger_matching() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), fixture_motion);
    // Notes: C4 recalled, E2 missed. Presses: C4 run (right), D2 run (wrong key).
    let v = f1_json(dir.path(), &["--level", "note"]);
    let t = &v["summary"]["both"]["tally"];
    assert_eq!(
        (
            t["tp_detected"].as_u64(),
            t["fp"].as_u64(),
            t["tp_truth"].as_u64(),
            t["fn_"].as_u64()
        ),
        (Some(1), Some(1), Some(1), Some(1)),
        "{v}"
    );
    // The same motion with C4 pressed by the right index instead of the thumb.
    let dir2 = tempfile::tempdir().unwrap();
    write_dataset(dir2.path(), |hand, finger, f| match (hand, finger) {
        (Hand::Right, Finger::Thumb) => over("C4", HOVER),
        (Hand::Right, Finger::Index) => fixture_motion(Hand::Right, Finger::Thumb, f),
        _ => fixture_motion(hand, finger, f),
    });
    let key_only = f1_json(dir2.path(), &[]);
    assert_eq!(
        key_only["summary"]["both"]["tally"]["tp_detected"], 21,
        "any finger counts for key matching"
    );
    let with_finger = f1_json(dir2.path(), &["--match", "key-finger"]);
    assert_eq!(
        counts(&with_finger["summary"]["both"]["tally"]),
        (0, 33, 36),
        "{with_finger}"
    );
}

#[test]
fn per_piece_csv_and_table_output() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), fixture_motion);
    let csv = dir.path().join("per_piece.csv");
    let out = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        dir.path().to_str().unwrap(),
        "--per-piece",
        csv.to_str().unwrap(),
        "--by",
        "difficulty",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("captured motion") && text.contains("difficulty 2"),
        "{text}"
    );
    let written = std::fs::read_to_string(&csv).unwrap();
    let mut lines = written.lines();
    assert_eq!(
        lines.next(),
        Some("piece_id,difficulty,period,precision,recall,f1,tp,fp,fn,left_f1,right_f1")
    );
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("p1,2,Classical,0.636364,0.583333,"),
        "{written}"
    );
}

#[test]
fn pose_reports_missing_joints_as_absent() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = write_dataset(dir.path(), fixture_motion);
    // A fingertip-only prediction: the captured tips, 5 mm higher.
    let piece = PieceId::new("p1").unwrap();
    let captured = motion::read(&dataset.motion_path(&piece)).unwrap();
    let tips = Joint::fingertips();
    let lift = |hand: Hand| -> Vec<Vec3> {
        (0..N_FRAMES)
            .flat_map(|f| {
                tips.map(|j| captured.position(hand, f, j).unwrap() + Vec3::new(0.0, 0.0, 0.005))
            })
            .collect()
    };
    let pred_dir = dir.path().join("pred");
    motion::write(
        &pred_dir.join("p1.parquet"),
        &Motion::new(tips.to_vec(), lift(Hand::Left), lift(Hand::Right)).unwrap(),
    )
    .unwrap();
    let out = tipiano(&[
        "metrics",
        "pose",
        "--dataset",
        dir.path().to_str().unwrap(),
        "--motion",
        pred_dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert!(
        (v["tip_mm"]["both"].as_f64().unwrap() - 5.0).abs() < 1e-3,
        "{v}"
    );
    assert!(
        v["wrist_mm"]["both"].is_null() && v["mpjpe_mm"]["left"].is_null(),
        "{v}"
    );
    assert_eq!(
        v["reference"], "captured motion",
        "no truth/ folder: compared with motion/"
    );
    let text = stdout(&tipiano(&[
        "metrics",
        "pose",
        "--dataset",
        dir.path().to_str().unwrap(),
        "--motion",
        pred_dir.to_str().unwrap(),
    ]));
    assert!(text.contains("–"), "{text}");
}

#[test]
fn bad_arguments_and_missing_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), fixture_motion);
    let d = dir.path().to_str().unwrap();
    let out = tipiano(&["metrics", "f1", "--dataset", d, "--thresholds", "white=-1"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("give both thresholds"));
    let out = tipiano(&["metrics", "f1", "--dataset", d, "--split", "test"]);
    assert_fails(&out, 1, &["no splits.csv"]);
    // A misspelt motion is not taken for a folder: refused with the choices before any work.
    let out = tipiano(&["metrics", "f1", "--dataset", d, "--motion", "captued"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out)
            .contains("`captued` is not captured, truth, synthesized or a folder that exists"),
        "{}",
        stderr(&out)
    );
    // A folder without the piece's file names the file.
    let empty = dir.path().join("pred");
    std::fs::create_dir(&empty).unwrap();
    let out = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        d,
        "--motion",
        empty.to_str().unwrap(),
    ]);
    assert_fails(&out, 1, &["pred/p1.parquet"]);
}

#[test]
fn calibrate_reports_onset_heights_per_colour() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), fixture_motion);
    let out = tipiano(&[
        "metrics",
        "calibrate",
        "--dataset",
        dir.path().to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    // At C4's onset (frame 12) the thumb hovers at 30 mm; at E2's (frame 18) the pinky is at −6 mm.
    // Quantiles interpolate between the two as numpy's default does: p05 = −6 + 0.05 · 36.
    assert_eq!(v["white"]["n"], 2);
    for (q, mm) in [("p05_mm", -4.2), ("median_mm", 12.0), ("p95_mm", 28.2)] {
        assert!(
            (v["white"][q].as_f64().unwrap() - mm).abs() < 1e-3,
            "{q}: {v}"
        );
    }
    assert_eq!(v["black"]["n"], 0);
}

#[test]
fn skeleton_validity_tells_the_performer_s_hands_from_the_noisy_capture() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sim");
    let r = root.to_str().unwrap();
    let out = tipiano(&[
        "corpus", "generate", "--out", r, "--pieces", "2", "--seed", "6",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let pose = |motion: &str, reference: &str| {
        let out = tipiano(&[
            "metrics",
            "pose",
            "--dataset",
            r,
            "--motion",
            motion,
            "--reference",
            reference,
            "--json",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        serde_json::from_str::<serde_json::Value>(&stdout(&out)).unwrap()
    };
    let v = pose("truth", "captured");
    let sk = &v["skeleton"];
    let figure = |key: &str| sk[key]["both"].as_f64().unwrap();
    // The performer's hands keep their bones and the limits it obeys; the capture's drifting
    // error (a few millimetres a joint, each finger on its own) stretches bones and bends
    // fingers past them, many times as often.
    assert!(figure("bone_error_mm") < 0.1, "{sk}");
    assert!(
        figure("reference_bone_error_mm") > 0.3
            && figure("reference_bone_error_mm") > 5.0 * figure("bone_error_mm"),
        "{sk}"
    );
    assert!(figure("breaking_share") < 0.002, "{sk}");
    assert!(
        figure("reference_breaking_share") > 0.005
            && figure("reference_breaking_share") > 10.0 * figure("breaking_share"),
        "{sk}"
    );
    assert!(
        sk["by_limit"][0]["overflexed"].as_f64().unwrap() < 0.001,
        "{sk}"
    );
    // The same pair the other way round: the figures swap sides.
    let w = pose("captured", "truth");
    assert_eq!(
        w["skeleton"]["breaking_share"],
        sk["reference_breaking_share"]
    );
    assert_eq!(
        w["skeleton"]["bone_error_mm"],
        sk["reference_bone_error_mm"]
    );
    let text = stdout(&tipiano(&[
        "metrics",
        "pose",
        "--dataset",
        r,
        "--motion",
        "captured",
    ]));
    assert!(text.contains("frames breaking a joint limit"), "{text}");
}

#[test]
fn validity_needs_no_reference_and_tells_the_performer_s_hands_from_the_noisy_capture() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sim");
    let r = root.to_str().unwrap();
    let out = tipiano(&[
        "corpus", "generate", "--out", r, "--pieces", "2", "--seed", "6",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let validity = |motion: &str| {
        let out = tipiano(&[
            "metrics",
            "validity",
            "--dataset",
            r,
            "--motion",
            motion,
            "--json",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        serde_json::from_str::<serde_json::Value>(&stdout(&out)).unwrap()
    };
    let truth = validity("truth");
    let captured = validity("captured");
    for hand in 0..2 {
        let (t, c) = (&truth["hands"][hand], &captured["hands"][hand]);
        assert!(t["frames"].as_u64().unwrap() > 1000, "{t}");
        assert_eq!(t["frames"], c["frames"]);
        // Both pieces have a capture: the truth is judged against the pianist's bones.
        assert_eq!(
            (&t["bones_from_capture"], &t["bones_from_networks"]),
            (&2.into(), &0.into())
        );
        // The performer keeps its bones within 5 % in every frame; the capture's drifting error
        // (a few millimetres a joint) puts most frames' shortest bones beyond it, and its
        // fingertips into the keys.
        assert_eq!(t["bone_frames"], 0, "{t}");
        assert!(t["squeeze_max_pct"].as_f64().unwrap() < 5.0, "{t}");
        let share = |v: &serde_json::Value, key: &str| {
            v[key].as_f64().unwrap() / v["frames"].as_f64().unwrap()
        };
        assert!(share(c, "bone_frames") > 0.4, "{c}");
        assert!(
            share(c, "key_frames") > share(t, "key_frames") + 0.02,
            "{c} {t}"
        );
        // The noise bends the capture's fingers past their limits five times as often as the
        // performer's own.
        assert!(share(t, "limit_frames") < 0.002, "{t}");
        assert!(
            share(c, "limit_frames") > 5.0 * share(t, "limit_frames").max(0.001),
            "{c} {t}"
        );
    }
    assert_eq!(truth["thresholds"]["speed_m_s"], 5.0);
    // Each piece names its worst moments with time, frame and joint.
    let piece = &captured["pieces"][0];
    let moment = &piece["hands"][0]["bones"]["worst"][0];
    assert!(moment["time_s"].as_f64().is_some(), "{moment}");
    assert!(moment["what"].as_str().unwrap().contains('-'), "{moment}");
    let text = stdout(&tipiano(&[
        "metrics",
        "validity",
        "--dataset",
        r,
        "--motion",
        "captured",
    ]));
    assert!(text.contains("frames with a bone beyond ±5 %"), "{text}");
    assert!(text.contains("worst moments, bones:"), "{text}");
}
