//! Stages 2 to 4 from the command line: the shipped models load and run, the guarantees hold
//! against networks that try to break them (Stage 4's anchors are Stage 3's exactly), broken
//! networks are refused by name, and tract and ONNX Runtime agree; external embeddings reach
//! the windows and the networks.

use crate::common::{
    assert_fails, copy_dir, python_with, run_python, staging_left_in, stderr, tipiano,
};
use data_schema::dataset::Dataset;
use data_schema::keyboard::Keyboard;
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::splits::Split;
use data_schema::{Finger, Hand, Joint};
use std::path::{Path, PathBuf};
use synth::stage1::{Press, press_spans};

fn fixture(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(path)
}

/// Three real performances (Mozart K.265 twice, Für Elise) simulated, extracted, split one
/// piece each way, with a prior from the training piece.
fn prepared(dir: &Path) -> PathBuf {
    let root = dir.join("sim");
    let r = root.to_str().unwrap();
    let midi: Vec<String> = [
        "mozart_k265_var1_hands.mid",
        "mozart_k265_var1_raw.mid",
        "fuer_elise_hands.mid",
    ]
    .iter()
    .map(|f| fixture(&format!("performances/{f}")).display().to_string())
    .collect();
    let mut generate = vec!["corpus", "generate", "--out", r, "--seed", "2", "--midi"];
    generate.extend(midi.iter().map(String::as_str));
    for args in [
        generate,
        vec!["annot", "extract", "--dataset", r],
        vec!["split", "--dataset", r, "--ratios", "1/1/1"],
        vec!["prior", "build", "--dataset", r],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    root
}

/// `tipiano synth --dataset root --out out --json extra…`, to run as it is or with its
/// environment changed.
fn synth_command(root: &Path, out: &Path, extra: &[&str]) -> std::process::Command {
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_tipiano"));
    command
        .args(["synth", "--dataset", root.to_str().unwrap()])
        .args(["--out", out.to_str().unwrap(), "--json"])
        .args(extra);
    command
}

fn synth(root: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    synth_command(root, out, extra).output().unwrap()
}

/// `tipiano synth windows --dataset root --out out --json extra…`: the trainer's file.
fn windows_of(root: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_tipiano"))
        .args(["synth", "windows", "--dataset", root.to_str().unwrap()])
        .args(["--out", out.to_str().unwrap(), "--json"])
        .args(extra)
        .output()
        .unwrap()
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The test piece's motion in `dir`.
fn read(dir: &Path, piece: &str) -> Motion {
    motion::read(&dir.join(format!("{piece}.parquet"))).unwrap()
}

/// Per hand and frame, which fingers press, as Stage 1 and the masking decide it.
fn pressing(root: &Path, piece: &str, hand: Hand) -> Vec<[bool; 5]> {
    let dataset = Dataset::open(root).unwrap();
    let meta = dataset
        .pieces(Some(Split::Test))
        .unwrap()
        .into_iter()
        .find(|p| p.piece_id.as_str() == piece)
        .unwrap();
    let best = data_schema::tables::fingering::Choice::Best;
    let music = synth::inputs::Music::read(&dataset, best).unwrap();
    let presses: Vec<Press> = music.presses(&meta.piece_id).to_vec();
    let n = meta.n_frames as usize;
    synth::features::press_mask(&press_spans(hand, &presses, dataset.info().fps, n), n)
}

/// The table's row labels, in order.
fn methods(report: &serde_json::Value) -> Vec<&str> {
    report["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["method"].as_str().unwrap())
        .collect()
}

fn test_piece(root: &Path) -> String {
    let dataset = Dataset::open(root).unwrap();
    let test = dataset.pieces(Some(Split::Test)).unwrap();
    assert_eq!(test.len(), 1);
    test[0].piece_id.as_str().to_string()
}

/// Asserts that `kept`'s anchors (the wrist, the fingertips) are `stage3`'s bit for bit in
/// every frame but those Stage 4.4 says it moved (`repairs`: the report's `pose.repairs`, for a
/// dataset of one piece), and that it counts each such frame; a frame it says it pulled a
/// fingertip back in has one moved.
fn anchors_kept(stage3: &Motion, kept: &Motion, repairs: &serde_json::Value) {
    let repairs = repairs.as_array().unwrap();
    assert!(repairs.len() <= 1, "one piece: {repairs:?}");
    for hand in Hand::BOTH {
        let of_hand = |field: &str| repairs.first().map(|p| &p["hands"][hand.index()][field]);
        let count = |v: Option<&serde_json::Value>| v.map_or(0, |v| v.as_u64().unwrap() as usize);
        let (mut anchors, mut tips) = (0, 0);
        for t in 0..kept.n_frames() {
            let moved = |j: Joint| kept.position(hand, t, j) != stage3.position(hand, t, j);
            let tip = Joint::fingertips().into_iter().any(moved);
            anchors += usize::from(moved(Joint::WRIST) || tip);
            tips += usize::from(tip);
        }
        assert_eq!(
            anchors,
            count(of_hand("anchors_moved")),
            "{hand:?} anchors: {repairs:?}"
        );
        let pulled = count(of_hand("tips_pulled").map(|t| &t["frames"]));
        assert!(
            tips >= pulled,
            "{hand:?}: {tips} frames with a tip moved, {pulled} pulled"
        );
    }
}

#[test]
fn networks_that_push_every_tip_half_a_metre_away_are_held_to_the_guarantees() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let piece = test_piece(&root);
    let stage1_dir = dir.path().join("s1");
    json(&synth(&root, &stage1_dir, &["--stage", "1"]));
    let huge = fixture("models/huge");
    let out = dir.path().join("s3");
    let report = json(&synth(
        &root,
        &out,
        &["--stage", "3", "--models", huge.to_str().unwrap()],
    ));
    let labels = methods(&report);
    assert_eq!(
        labels,
        [
            "captured motion",
            "Stage 1",
            "Stage 2.1",
            "Stage 2.2",
            "Stage 2.3",
            "Stage 3"
        ]
    );
    let s1 = read(&stage1_dir, &piece);
    let s3 = read(&out, &piece);
    let tips = Finger::ALL.map(Joint::tip);
    assert_eq!(s3.joints()[0], Joint::WRIST);
    assert_eq!(&s3.joints()[1..], &tips);
    // The base is the tips' centroid plus the prior's region offset: the wrist is at most the
    // largest offset plus the clamp's diagonal away from the centroid.
    let prior: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("prior.json")).unwrap()).unwrap();
    let largest_offset = prior["hands"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|h| h["wrist"].as_array().unwrap().iter())
        .map(|r| {
            let o: Vec<f32> = serde_json::from_value(r["offset"].clone()).unwrap();
            glam::Vec3::new(o[0], o[1], o[2]).length()
        })
        .fold(0.0, f32::max);
    let reach = largest_offset + synth::guarantees::WRIST_LIMIT * 3f32.sqrt() + 1e-4;
    let mut pressed_frames = 0;
    let mut widest = 0.0f32;
    for hand in Hand::BOTH {
        let mask = pressing(&root, &piece, hand);
        for (t, m) in mask.iter().enumerate() {
            for (f, &tip) in tips.iter().enumerate() {
                let a = s1.position(hand, t, tip).unwrap();
                let b = s3.position(hand, t, tip).unwrap();
                let d = b - a;
                assert!(
                    d.abs().max_element() <= synth::guarantees::TIP_LIMIT + 1e-6,
                    "{hand} frame {t} finger {f}: moved {d} from Stage 1"
                );
                widest = widest.max(d.x.abs());
                if m[f] {
                    pressed_frames += 1;
                    assert_eq!(
                        (b.y, b.z),
                        (a.y, a.z),
                        "{hand} frame {t}: pressing finger {f} left Stage 1's Y/Z"
                    );
                }
            }
            let centroid = tips
                .iter()
                .map(|&j| s3.position(hand, t, j).unwrap())
                .sum::<glam::Vec3>()
                / 5.0;
            let wrist = s3.position(hand, t, Joint::WRIST).unwrap();
            assert!(
                (wrist - centroid).length() <= reach,
                "{hand} frame {t}: wrist {wrist} beyond {reach} m of the tips' centroid {centroid}"
            );
        }
    }
    assert!(pressed_frames > 1000, "{pressed_frames} pressing frames");
    assert!(
        (widest - synth::guarantees::TIP_LIMIT).abs() < 1e-4,
        "the clamp is reached, not avoided: {widest}"
    );
    // Key contact is Stage 1's: every pressing tip is where Stage 1 put it.
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows[5]["f1"]["recall"], rows[1]["f1"]["recall"]);

    // Without the masking, the same networks move pressing fingers off their keys.
    let loose = dir.path().join("loose");
    json(&synth(
        &root,
        &loose,
        &[
            "--stage",
            "2",
            "--models",
            huge.to_str().unwrap(),
            "--no-masking",
        ],
    ));
    let unmasked = read(&loose, &piece);
    let mask = pressing(&root, &piece, Hand::Right);
    let (t, f) = mask
        .iter()
        .enumerate()
        .find_map(|(t, m)| m.iter().position(|&p| p).map(|f| (t, f)))
        .unwrap();
    let a = s1.position(Hand::Right, t, tips[f]).unwrap();
    let b = unmasked.position(Hand::Right, t, tips[f]).unwrap();
    assert!(
        (b.z - a.z - synth::guarantees::TIP_LIMIT).abs() < 1e-5,
        "{a} → {b}"
    );
}

/// Stage 4 networks that put every joint half a metre away, where no hand reaches: the
/// anchors are Stage 3's bit for bit but in the frames the report says Stage 4.4 moved them,
/// and no frame is left off the pianist's bones by more than 5 %, as the report says.
#[test]
fn stage_4_keeps_the_hands_hands_whatever_the_networks_say_and_counts_what_it_moved() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let piece = test_piece(&root);
    let huge = fixture("models/huge");
    let models = ["--models", huge.to_str().unwrap()];
    let stage3_dir = dir.path().join("s3");
    json(&synth(
        &root,
        &stage3_dir,
        &[&["--stage", "3"][..], &models].concat(),
    ));
    let out = dir.path().join("s4");
    let report = json(&synth(
        &root,
        &out,
        &[&["--stage", "4"][..], &models].concat(),
    ));
    assert_eq!(
        report["pose"]["bones_from_capture"], 1,
        "{}",
        report["pose"]
    );
    let repairs = &report["pose"]["repairs"];
    assert_eq!(repairs[0]["piece_id"], piece, "{repairs}");
    let (s3, s4) = (read(&stage3_dir, &piece), read(&out, &piece));
    anchors_kept(&s3, &s4, repairs);
    let dataset = Dataset::open(&root).unwrap();
    let captured = read(&dataset.root().join("motion"), &piece);
    for hand in Hand::BOTH {
        let bones = metrics::skeleton::hand_bones(&captured, hand).unwrap();
        let beyond = (0..s4.n_frames())
            .filter(|&t| {
                let at = |j: Joint| s4.position(hand, t, j).unwrap();
                metrics::skeleton::bones()
                    .into_iter()
                    .enumerate()
                    .any(|(b, (parent, child))| {
                        (at(parent).distance(at(child)) / bones[b] - 1.0).abs() > 0.05
                    })
            })
            .count();
        // Every frame the networks placed is off the pianist's bones; Stage 4.4 fits every
        // finger back onto them, its fingertip moved where no bend within the finger's range
        // reaches it (with every joint half a metre off, in every frame), and leaves none.
        let kept = &repairs[0]["hands"][hand.index()];
        assert_eq!(beyond, 0, "{hand:?}: {kept}");
        assert_eq!(kept["bones_left"], 0, "{hand:?}: {kept}");
        assert_eq!(kept["tips_to_bones"]["frames"], s4.n_frames(), "{hand:?}");
        assert!(
            kept["bones_fitted"].as_u64().unwrap() > 0,
            "{hand:?}: {kept}"
        );
    }
}

#[test]
fn broken_networks_are_refused_by_name_and_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let out = dir.path().join("out");
    let run = |models: &Path| {
        synth(
            &root,
            &out,
            &["--stage", "3", "--models", models.to_str().unwrap()],
        )
    };
    let nan = run(&fixture("models/nan"));
    assert_fails(&nan, 1, &["nan/r2.onnx", "residual", "NaN"]);
    assert!(!out.exists(), "nothing written");
    let renamed = run(&fixture("models/renamed"));
    assert_fails(&renamed, 1, &["renamed/r1.onnx", "positions", "r1.json"]);
    let missing = dir.path().join("no-models");
    std::fs::create_dir(&missing).unwrap();
    assert_fails(&run(&missing), 1, &["no-models/r1.json"]);
    let corrupt = dir.path().join("corrupt");
    std::fs::create_dir(&corrupt).unwrap();
    for name in ["r1", "r2", "wrist"] {
        for ext in ["json", "onnx"] {
            std::fs::copy(
                fixture(&format!("models/huge/{name}.{ext}")),
                corrupt.join(format!("{name}.{ext}")),
            )
            .unwrap();
        }
    }
    // One byte of a network changed, its card kept: refused before it runs, naming both
    // hashes (it ran before, and moved the motion).
    let mut flipped = std::fs::read(corrupt.join("r1.onnx")).unwrap();
    let at = flipped.len() - 20;
    flipped[at] ^= 0x01;
    std::fs::write(corrupt.join("r1.onnx"), &flipped).unwrap();
    let kept = card_hash(&corrupt, "r1");
    assert_fails(
        &run(&corrupt),
        1,
        &[
            "corrupt/r1.onnx",
            "is not the file its card",
            &kept,
            &onnx::store::sha256(&flipped),
        ],
    );
    std::fs::copy(fixture("models/huge/r1.onnx"), corrupt.join("r1.onnx")).unwrap();
    // A card of another network in its place.
    std::fs::copy(corrupt.join("r2.json"), corrupt.join("r1.json")).unwrap();
    assert_fails(
        &run(&corrupt),
        1,
        &[
            "corrupt/r1.json",
            "is the card of r2 (stage 2.2)",
            "network r1 (stage 2.1)",
        ],
    );
    std::fs::copy(fixture("models/huge/r1.json"), corrupt.join("r1.json")).unwrap();
    // Bytes that are no ONNX at all, with a card that vouches for them: ort's own refusal.
    std::fs::write(corrupt.join("r2.onnx"), b"not a protobuf at all").unwrap();
    sign(&corrupt, "r2");
    assert_fails(
        &run(&corrupt),
        1,
        &["corrupt/r2.onnx", "not a usable ONNX model"],
    );
    // Stage 4 from a folder with Stages 2–3 only, then with a pose card that lacks the hand
    // it gives a dataset without captured motion.
    let stage4 = |models: &Path| {
        synth(
            &root,
            &out,
            &["--stage", "4", "--models", models.to_str().unwrap()],
        )
    };
    let no_pose = dir.path().join("no-pose");
    std::fs::create_dir(&no_pose).unwrap();
    for name in ["r1", "r2", "wrist"] {
        for ext in ["json", "onnx"] {
            let file = format!("{name}.{ext}");
            std::fs::copy(fixture(&format!("models/huge/{file}")), no_pose.join(&file)).unwrap();
        }
    }
    assert_fails(&stage4(&no_pose), 1, &["no-pose/pose.json"]);
    for name in ["pose", "pose_refine"] {
        for ext in ["json", "onnx"] {
            let file = format!("{name}.{ext}");
            std::fs::copy(fixture(&format!("models/huge/{file}")), no_pose.join(&file)).unwrap();
        }
    }
    let card = no_pose.join("pose.json");
    let mut fields: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&card).unwrap()).unwrap();
    fields.as_object_mut().unwrap().remove("default_bones_m");
    std::fs::write(&card, fields.to_string()).unwrap();
    assert_fails(
        &stage4(&no_pose),
        1,
        &["no-pose/pose.json", "default_bones_m"],
    );
    assert!(!out.exists(), "nothing written");
    // An input name holding a NUL byte: ort-tract would abort the process on it (a panic
    // across its C boundary), so it is refused before ort sees the file.
    let nul = dir.path().join("nul");
    std::fs::create_dir(&nul).unwrap();
    for entry in std::fs::read_dir(&corrupt).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, nul.join(path.file_name().unwrap())).unwrap();
    }
    // Renamed everywhere (graph input and the nodes that read it), so only the name is wrong.
    let mut broken = std::fs::read(fixture("models/huge/r1.onnx")).unwrap();
    let at: Vec<usize> = (0..broken.len() - 3)
        .filter(|&i| &broken[i..i + 4] == b"tips")
        .collect();
    assert!(!at.is_empty(), "R1 takes `tips`");
    for i in at {
        broken[i + 2] = 0;
    }
    std::fs::write(nul.join("r1.onnx"), broken).unwrap();
    sign(&nul, "r1");
    assert_fails(&run(&nul), 1, &["nul/r1.onnx", "\"ti\\0s\"", "NUL byte"]);
    assert!(!out.exists(), "nothing written");
    // A graph output that no node makes: tract-onnx 0.23 indexes it and panics, which behind
    // ort-tract's C boundary aborted the process (found by the `onnx` fuzz target).
    let mut orphan = std::fs::read(fixture("models/huge/r1.onnx")).unwrap();
    let last = (0..orphan.len() - 7)
        .rev()
        .find(|&i| &orphan[i..i + 8] == b"residual")
        .expect("R1 gives `residual`");
    orphan[last + 7] = b'X';
    std::fs::write(nul.join("r1.onnx"), orphan).unwrap();
    sign(&nul, "r1");
    assert_fails(&run(&nul), 1, &["nul/r1.onnx", "not a usable ONNX model"]);
    assert!(!out.exists(), "nothing written");
    // A card that lists the test piece among its training pieces: refused unless asked.
    let piece = test_piece(&root);
    let card_path = corrupt.join("wrist.json");
    let mut card: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&card_path).unwrap()).unwrap();
    card["training"]["train_pieces"] = serde_json::json!([piece]);
    std::fs::write(&card_path, card.to_string()).unwrap();
    std::fs::copy(fixture("models/huge/r2.onnx"), corrupt.join("r2.onnx")).unwrap();
    sign(&corrupt, "r2");
    assert_fails(
        &run(&corrupt),
        1,
        &["trained or validated on 1 of the pieces", "--allow-leakage"],
    );
    let allowed = json(&synth(
        &root,
        &out,
        &[
            "--stage",
            "3",
            "--models",
            corrupt.to_str().unwrap(),
            "--allow-leakage",
        ],
    ));
    assert_eq!(allowed["leaked"], serde_json::json!([piece]));
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tipiano-synth-"))
        .collect();
    assert!(left.is_empty(), "staging folders left: {left:?}");
}

#[test]
fn the_shipped_models_run_and_tract_agrees_with_onnx_runtime() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let piece = test_piece(&root);
    let stage3_dir = dir.path().join("s3");
    json(&synth(&root, &stage3_dir, &["--stage", "3"]));
    let stage3 = read(&stage3_dir, &piece);
    assert_eq!(stage3.joints().len(), 6);
    let tract_dir = dir.path().join("tract");
    let report = json(&synth(
        &root,
        &tract_dir,
        &["--stage", "4", "--keep-stages"],
    ));
    assert_eq!(report["backend"], "tract");
    assert_eq!(report["models"], onnx::store::BUILT_IN);
    let tract = read(&tract_dir, &piece);
    assert!(tract.joints().iter().copied().eq(Joint::all()));
    // The anchors are Stage 3's, bit for bit, but where Stage 4.4 says it moved them.
    anchors_kept(&stage3, &tract, &report["pose"]["repairs"]);
    let rows = methods(&report);
    assert_eq!(
        &rows[5..],
        [
            "Stage 3",
            "Stage 4.1",
            "Stage 4.2",
            "Stage 4.3",
            "Stage 4.4"
        ]
    );
    assert_eq!(report["pose"]["bones_from_capture"], 1);
    // Stage 1's and Stage 2.3's tips scored on the same frames, pressing and free apart: the
    // refinement keeps the pressing ones where Stage 1 put them (masking, within a millimetre)
    // and does not lose the free ones. It brings the free ones nearer the truth over the
    // simulated test split (34.8 -> 22.5 mm, README), not on every piece: on this real Mozart
    // performance the position prior alone places them as well (21.0 mm against 21.5 with the
    // shipped networks), so one piece can hold the refinement only to a tenth of Stage 1's error.
    let split = |i: usize, field: &str| report["press_split"][i][1][field].as_f64().unwrap();
    assert_eq!(report["press_split"][1][0], "Stage 2.3");
    assert_eq!(split(0, "pressing_share"), split(1, "pressing_share"));
    assert!(
        (split(1, "pressing_mm") - split(0, "pressing_mm")).abs() < 1.0,
        "{}",
        report["press_split"]
    );
    assert!(
        split(1, "free_mm") < 1.1 * split(0, "free_mm"),
        "{}",
        report["press_split"]
    );

    // Without a capture of the piece (MIDI alone), the hand is the networks' default one:
    // the joints come out nearer its bones than those made for the pianist's, the anchors
    // are Stage 3's but where Stage 4.4 moved them, and the rows against a capture are gone.
    let bare = dir.path().join("bare");
    copy_dir(&root, &bare);
    std::fs::remove_file(bare.join("motion").join(format!("{piece}.parquet"))).unwrap();
    let default_dir = dir.path().join("default-hand");
    let default_report = json(&synth(&bare, &default_dir, &["--stage", "4"]));
    assert_eq!(default_report["pose"]["bones_default"], 1);
    assert_eq!(default_report["pose"]["bones_from_capture"], 0);
    let rows = methods(&default_report);
    assert_eq!(rows.first(), Some(&"Stage 1"), "{rows:?}");
    assert!(
        default_report["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["vs_captured"].is_null())
    );
    let card: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/pose.json"))
            .unwrap(),
    )
    .unwrap();
    let default_bones: Vec<f32> = card["default_bones_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_f64().unwrap() as f32)
        .collect();
    let from_default = read(&default_dir, &piece);
    let off_default = |m: &Motion| -> f32 {
        Hand::BOTH
            .iter()
            .flat_map(|&h| metrics::skeleton::hand_bones(m, h).unwrap())
            .zip(default_bones.iter().cycle())
            .map(|(b, d)| (b - d).abs())
            .sum()
    };
    assert!(
        off_default(&from_default) < off_default(&tract),
        "{} vs {}",
        off_default(&from_default),
        off_default(&tract)
    );
    anchors_kept(&stage3, &from_default, &default_report["pose"]["repairs"]);

    let Some(python) = python_with(&["onnxruntime"]) else {
        return;
    };
    let found = std::process::Command::new(&python)
        .args([
            "-c",
            "import glob, os, onnxruntime; print(sorted(glob.glob(os.path.join(os.path.dirname(onnxruntime.__file__), 'capi', 'libonnxruntime.so*')))[-1])",
        ])
        .output()
        .unwrap();
    assert!(found.status.success(), "{}", stderr(&found));
    let lib = String::from_utf8(found.stdout).unwrap();
    let ort_dir = dir.path().join("ort");
    let out = synth_command(
        &root,
        &ort_dir,
        &["--stage", "4", "--keep-stages", "--backend", "onnxruntime"],
    )
    .env("ORT_DYLIB_PATH", lib.trim())
    .output()
    .unwrap();
    let ort_report = json(&out);
    assert_eq!(ort_report["backend"], "onnxruntime");
    // Per frame, the largest difference of a coordinate between the two backends' motion.
    let differences = |a: &Motion, b: &Motion| -> Vec<f32> {
        let joints = a.joints().len();
        let mut per_frame = vec![0.0f32; a.n_frames()];
        for hand in Hand::BOTH {
            let frames = a
                .positions(hand)
                .chunks(joints)
                .zip(b.positions(hand).chunks(joints));
            for (worst, (p, q)) in per_frame.iter_mut().zip(frames) {
                for (p, q) in p.iter().zip(q) {
                    *worst = worst.max((*p - *q).abs().max_element());
                }
            }
        }
        per_frame
    };
    // The networks, Stage 4.3 included (its smoothing is Rust's): the same to a tenth of a
    // millimetre in every frame.
    let smoothed = |d: &Path| read(&d.join("stages").join("stage-4.3"), &piece);
    let networks = differences(&smoothed(&tract_dir), &smoothed(&ort_dir));
    let worst = networks.iter().copied().fold(0.0, f32::max);
    assert!(
        worst <= 1e-4,
        "tract and ONNX Runtime differ by {worst} m at Stage 4.3"
    );
    // Stage 4.4's fits are decisions at thresholds, which the backends' last bits can tip the
    // other way (a 5 µm difference became 0.48 mm in one frame of 1 494 here; on the
    // simulated test split, up to 64 mm where a hand is slowed a frame more, README): the
    // motion written agrees in all but a few frames, not in every one.
    let ort = read(&ort_dir, &piece);
    let written = differences(&tract, &ort);
    let apart = written.iter().filter(|&&d| d > 1e-4).count();
    assert!(
        apart * 100 <= written.len(),
        "tract and ONNX Runtime differ by more than 0.1 mm in {apart} of {} frames",
        written.len()
    );
    // Without the library named, a clear error instead of a panic.
    let missing = synth_command(
        &root,
        &dir.path().join("x"),
        &["--stage", "2", "--backend", "onnxruntime"],
    )
    .env_remove("ORT_DYLIB_PATH")
    .output()
    .unwrap();
    assert_fails(&missing, 1, &["ORT_DYLIB_PATH"]);
}

/// External embeddings (`--embeddings`) written by pyarrow, as a user with Aria embeddings
/// would: every window row carries its own frame's values, networks trained without them
/// refuse them, and networks trained on the wider context get them frame by frame.
#[test]
fn external_embeddings_reach_every_window_frame_and_the_networks() {
    let Some(python) = python_with(&["pyarrow", "numpy"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let piece = test_piece(&root);
    let embeddings = |mode: &str| -> PathBuf {
        let path = dir.path().join(format!("embeddings-{mode}.parquet"));
        run_python(
            &python,
            "tests/embeddings_with_pyarrow.py",
            &[
                "write".as_ref(),
                root.as_os_str(),
                path.as_os_str(),
                mode.as_ref(),
            ],
        );
        path
    };
    let ramp = embeddings("ramp");
    let windows = dir.path().join("windows.parquet");
    let written = json(&windows_of(
        &root,
        &windows,
        &["--embeddings", ramp.to_str().unwrap()],
    ));
    assert_eq!(written["context_width"], 16, "{written}");
    // The embeddings frame by frame; Stage 4's joints and the pianist's bones row by row.
    for (mode, says) in [
        ("check", "window rows carry the embeddings"),
        ("pose", "carry their frame's joints and the pianist's bones"),
    ] {
        let checked = run_python(
            &python,
            "tests/embeddings_with_pyarrow.py",
            &[mode.as_ref(), root.as_os_str(), windows.as_os_str()],
        );
        assert!(checked.contains(says), "{checked}");
    }

    let shipped = synth(
        &root,
        &dir.path().join("refused"),
        &["--stage", "2", "--embeddings", ramp.to_str().unwrap()],
    );
    assert_fails(
        &shipped,
        1,
        &["r2.json", "(\"context\", 16)", "--embeddings"],
    );
    let short = dir.path().join("short.parquet");
    std::fs::write(&short, b"PAR1 but not Parquet").unwrap();
    let unreadable = synth(
        &root,
        &dir.path().join("refused"),
        &["--stage", "2", "--embeddings", short.to_str().unwrap()],
    );
    assert_fails(&unreadable, 1, &["short.parquet"]);
    assert!(!dir.path().join("refused").exists());

    // The embedded/ fixture proposes 0.01 m × the mean embedding value: none with zeros, so
    // Stage 3 is Stage 1 exactly; 10 mm on every tip's X (never masked) with ones.
    let embedded = fixture("models/embedded");
    let run = |mode: &str| -> Motion {
        let out = dir.path().join(format!("s3-{mode}"));
        json(&synth(
            &root,
            &out,
            &[
                "--stage",
                "3",
                "--models",
                embedded.to_str().unwrap(),
                "--embeddings",
                embeddings(mode).to_str().unwrap(),
            ],
        ));
        read(&out, &piece)
    };
    let (zero, one) = (run("0"), run("1"));
    let stage1_dir = dir.path().join("s1");
    json(&synth(&root, &stage1_dir, &["--stage", "1"]));
    let stage1 = read(&stage1_dir, &piece);
    // X moves a pressing tip only while it stays on its key ("blocked" where 10 mm would take
    // it off: #29's pianists press 10-40 mm in from a white key's front edge), and Stage 2.3
    // low-passes the residual after the masking, so the frames within the filter's reach of a
    // blocked press move less. Every other tip-frame moves the 10 mm.
    let keyboard = Keyboard::standard();
    // The low-pass's reach: a period and a half of its cut-off (0.25 s at 6 Hz).
    let reach_s = 1.5 / synth::stage2_3::TIP_CUTOFF_HZ;
    let reach = (reach_s * Dataset::open(&root).unwrap().info().fps.fps()).ceil() as usize;
    let (mut same, mut shifted, mut movable, mut total) = (0, 0, 0, 0);
    for hand in Hand::BOTH {
        let mask = pressing(&root, &piece, hand);
        for (f, finger) in Finger::ALL.into_iter().enumerate() {
            let tip = Joint::tip(finger);
            let n = stage1.n_frames();
            let blocked: Vec<bool> = (0..n)
                .map(|t| {
                    let s1 = stage1.position(hand, t, tip).unwrap();
                    let ahead = (s1 + glam::Vec3::new(0.01, 0.0, 0.0)).truncate();
                    mask[t][f] && keyboard.key_at(ahead) != keyboard.key_at(s1.truncate())
                })
                .collect();
            for t in 0..n {
                let s1 = stage1.position(hand, t, tip).unwrap();
                let z = zero.position(hand, t, tip).unwrap();
                let o = one.position(hand, t, tip).unwrap();
                same += usize::from(z.distance(s1) < 1e-5);
                total += 1;
                if !blocked[t.saturating_sub(reach)..(t + reach + 1).min(n)].contains(&true) {
                    movable += 1;
                    shifted += usize::from((o.x - z.x - 0.01).abs() < 1e-4);
                }
            }
        }
    }
    assert_eq!(same, total, "zero embeddings leave Stage 1 as it is");
    assert!(movable as f64 > 0.5 * total as f64, "{movable} of {total}");
    assert_eq!(
        shifted, movable,
        "tip-frames away from a blocked press that moved 10 mm in X ({total} in all)"
    );
}

#[test]
fn windows_refuse_a_captured_motion_without_the_whole_hand_naming_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let dataset = Dataset::open(&root).unwrap();
    let piece = dataset.pieces(Some(Split::Train)).unwrap()[0]
        .piece_id
        .as_str()
        .to_string();
    // A capture of the fingertips alone (as some rigs record): Stage 1's output of the piece.
    let tips = dir.path().join("tips");
    json(&synth(&root, &tips, &["--stage", "1", "--split", "train"]));
    assert!(read(&tips, &piece).joints().len() < Joint::COUNT);
    let captured = root.join("motion").join(format!("{piece}.parquet"));
    std::fs::copy(tips.join(format!("{piece}.parquet")), &captured).unwrap();
    let windows = dir.path().join("windows.parquet");
    let out = windows_of(&root, &windows, &[]);
    assert_fails(
        &out,
        1,
        &[
            captured.to_str().unwrap(),
            "needs all 21 joints of each hand",
        ],
    );
    assert!(!windows.exists());
}

#[test]
fn auto_fingering_drives_the_cascade_and_is_scored_against_the_experts() {
    // Beringer's fingerings imported as the truth: notes, hands and experts' fingers, no
    // motion at all (so the rows are key contact alone).
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("pig");
    let r = root.to_str().unwrap();
    let files = [
        "scales_c_major_fingering.txt",
        "scales_e_major_fingering.txt",
        "broken_chords_a_minor_fingering.txt",
    ]
    .map(|f| fixture(&format!("beringer/{f}")).display().to_string());
    let mut import = vec!["import", "pig", "--out", r, "--period", "Classical"];
    import.extend(["--difficulty", "3"]);
    import.extend(files.iter().map(String::as_str));
    for args in [import, vec!["split", "--dataset", r, "--ratios", "1/1/1"]] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    let piece = test_piece(&root);
    let report = json(&synth(
        &root,
        &dir.path().join("auto"),
        &["--stage", "2", "--fingering", "auto"],
    ));
    assert_eq!(report["fingering"], "auto");
    assert!(report["reference"].is_null());
    // The annotated fingering's rows, then the planner's.
    assert_eq!(
        methods(&report),
        [
            "Stage 1",
            "Stage 2.1",
            "Stage 2.2",
            "Stage 2.3",
            "Stage 1 (auto)",
            "Stage 2.1 (auto)",
            "Stage 2.2 (auto)",
            "Stage 2.3 (auto)"
        ]
    );
    assert_eq!(
        report["rows"][5]["vs_baseline"]["against"],
        "Stage 1 (auto)"
    );
    // The annotated run's motion went to a staging folder, gone now; --out has the planner's.
    let left = staging_left_in(dir.path());
    assert!(left.is_empty(), "{left:?}");
    assert!(
        dir.path()
            .join("auto")
            .join(format!("{piece}.parquet"))
            .exists()
    );
    for row in report["rows"].as_array().unwrap() {
        assert!(row["vs_reference"].is_null(), "{row}");
        assert!(row["f1"]["f1"].as_f64().unwrap() > 0.99, "{row}");
    }
    // auto's agreement with the experts, as `corpus plan` counts it on the same file.
    let agreement = &report["notes_fingering"]["vs_truth"];
    let plan = tipiano(&[
        "corpus",
        "plan",
        "--json",
        "--pig",
        &fixture(&format!("beringer/{piece}.txt"))
            .display()
            .to_string(),
    ]);
    let plan: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    assert_eq!(agreement["notes"], plan["auto"]["overall"]["notes"]);
    assert_eq!(agreement["matched"], plan["auto"]["overall"]["matched"]);
    let rate = agreement["matched"].as_f64().unwrap() / agreement["notes"].as_f64().unwrap();
    assert!((0.3..0.95).contains(&rate), "{agreement}");
    // A scale, one note at a time in each hand: nothing held by one finger, nothing stretched,
    // nothing repaired.
    let repair = &report["notes_fingering"]["repair"];
    assert_eq!(repair["found"]["notes"], agreement["notes"]);
    for what in ["found", "left"] {
        assert_eq!(repair[what]["finger_on_two_keys"], 0, "{repair}");
        assert_eq!(repair[what]["beyond_reach"], 0, "{repair}");
    }
    assert_eq!(repair["changed"], 0, "{repair}");
    // The planner alone, asked by name: its rows are labelled with it.
    let planner = json(&synth(
        &root,
        &dir.path().join("planner"),
        &["--stage", "2", "--fingering", "planner"],
    ));
    assert_eq!(planner["fingering"], "planner");
    let labels = methods(&planner);
    assert_eq!(labels.len(), 8);
    assert_eq!(
        labels[4..],
        [
            "Stage 1 (planner)",
            "Stage 2.1 (planner)",
            "Stage 2.2 (planner)",
            "Stage 2.3 (planner)"
        ]
    );
}

/// The SHA-256 the card of network `name` in `dir` records.
fn card_hash(dir: &Path, name: &str) -> String {
    let card: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(format!("{name}.json"))).unwrap()).unwrap();
    card["sha256"].as_str().unwrap().to_string()
}

/// Rewrites the card of network `name` in `dir` to vouch for its ONNX file as it is now, so
/// that a test of what lies beyond the hash check reaches it.
fn sign(dir: &Path, name: &str) {
    let card_path = dir.join(format!("{name}.json"));
    let mut card: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&card_path).unwrap()).unwrap();
    let onnx = std::fs::read(dir.join(format!("{name}.onnx"))).unwrap();
    card["sha256"] = onnx::store::sha256(&onnx).into();
    std::fs::write(&card_path, card.to_string()).unwrap();
}

/// The trainer's reader (`train.data.load`, numpy and pyarrow only) reads a windows file this
/// program wrote: every group of `train/contract.json` in the shapes the networks take, the
/// counts `synth windows` reported, no column the contract does not name. `python -m train
/// --help` answers without torch, and an --out that holds files is refused before torch is
/// needed. CI's venv has no torch, so it checks all three.
#[test]
fn the_trainer_reads_a_windows_file_this_program_wrote_without_torch() {
    let Some(python) = crate::common::python_with(&["numpy", "pyarrow"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let windows = dir.path().join("windows.parquet");
    let written = json(&windows_of(&root, &windows, &[]));
    let count = |key: &str| written[key].as_u64().unwrap().to_string();
    let read = run_python(
        &python,
        "tests/train_reads_windows.py",
        &[
            windows.as_os_str(),
            count("train_windows").as_ref(),
            count("val_windows").as_ref(),
            count("context_width").as_ref(),
        ],
    );
    assert!(read.contains("without torch"), "{read}");

    let trainer = |args: &[&str]| {
        std::process::Command::new(&python)
            .args(["-m", "train"])
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let help = trainer(&["--help"]);
    assert!(help.status.success(), "{}", stderr(&help));
    assert!(
        crate::common::stdout(&help).contains("--windows"),
        "{}",
        crate::common::stdout(&help)
    );
    let used = dir.path().join("models");
    std::fs::create_dir(&used).unwrap();
    std::fs::write(used.join("r1.onnx"), b"someone's network").unwrap();
    let w = windows.to_str().unwrap();
    let refused = trainer(&[
        "--windows",
        w,
        "--dataset",
        root.to_str().unwrap(),
        "--out",
        used.to_str().unwrap(),
    ]);
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("exists and holds files"),
        "{}",
        stderr(&refused)
    );
    assert_eq!(
        std::fs::read(used.join("r1.onnx")).unwrap(),
        b"someone's network"
    );
}

/// Every sub-stage is scored from memory as the cascade makes it; `--keep-stages` writes them
/// too, and `metrics` scoring each kept folder from the disk gives the report's row to the
/// last digit: the in-memory scores are the files' scores. Without it only the output is
/// written, and a rerun that no longer keeps them takes the earlier run's `stages/` away.
#[test]
fn kept_stages_score_from_the_disk_as_their_rows_scored_in_memory() {
    let dir = tempfile::tempdir().unwrap();
    let root = prepared(dir.path());
    let piece = test_piece(&root);
    let out = dir.path().join("s3");
    let report = json(&synth(&root, &out, &["--stage", "3", "--keep-stages"]));
    let stages = out.join("stages");
    let kept: Vec<String> = {
        let mut names: Vec<String> = std::fs::read_dir(&stages)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    assert_eq!(kept, ["stage-1", "stage-2.1", "stage-2.2", "stage-2.3"]);
    assert!(
        out.join(format!("{piece}.parquet")).is_file(),
        "Stage 3 is the output"
    );
    let rows = report["rows"].as_array().unwrap();
    let row = |label: &str| rows.iter().find(|r| r["method"] == label).unwrap();
    let r = root.to_str().unwrap();
    for (folder, label) in [
        ("stage-1", "Stage 1"),
        ("stage-2.1", "Stage 2.1"),
        ("stage-2.3", "Stage 2.3"),
    ] {
        let motion = stages.join(folder);
        assert!(motion.join(format!("{piece}.parquet")).is_file());
        let m = motion.to_str().unwrap();
        let f1 = json(&tipiano(&[
            "metrics",
            "f1",
            "--dataset",
            r,
            "--split",
            "test",
            "--motion",
            m,
            "--json",
        ]));
        for figure in ["precision", "recall", "f1"] {
            assert_eq!(
                f1["summary"]["both"][figure],
                row(label)["f1"][figure],
                "{label}: key-contact {figure}"
            );
        }
        let pose = json(&tipiano(&[
            "metrics",
            "pose",
            "--dataset",
            r,
            "--split",
            "test",
            "--motion",
            m,
            "--json",
        ]));
        assert_eq!(
            pose["tip_mm"],
            row(label)["vs_reference"]["tip_mm"],
            "{label}: fingertip error"
        );
    }
    let f1 = json(&tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        r,
        "--split",
        "test",
        "--motion",
        out.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(f1["summary"]["both"]["f1"], row("Stage 3")["f1"]["f1"]);

    json(&synth(&root, &out, &["--stage", "3", "--force"]));
    assert!(
        !stages.exists(),
        "a stages/ of another run is not left beside new motion"
    );
    let plain = dir.path().join("plain");
    json(&synth(&root, &plain, &["--stage", "2"]));
    let written: Vec<String> = std::fs::read_dir(&plain)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    assert_eq!(written, [format!("{piece}.parquet")], "the output alone");
}
