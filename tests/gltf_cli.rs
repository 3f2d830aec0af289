//! `tipiano export gltf`: a performed piece with its captured motion beside the truth, checked
//! by the Khronos validator and read back: the nodes, a joint's track frame by frame, a key
//! down exactly while its note sounds.

use crate::common::{assert_fails, mozart_corpus, node_with, stderr, tipiano};
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::tables::{motion, notes};
use data_schema::{Hand, Joint};
use gltf_json as json;
use std::path::Path;

/// A GLB file's JSON document and binary chunk.
fn read_glb(path: &Path) -> (json::Root, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[0..4], b"glTF");
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    assert_eq!(word(8), bytes.len());
    let json_len = word(12);
    assert_eq!(&bytes[16..20], b"JSON");
    let root: json::Root = json::deserialize::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    assert_eq!(&bytes[bin_at + 4..bin_at + 8], b"BIN\0");
    let bin = bytes[bin_at + 8..bin_at + 8 + word(bin_at)].to_vec();
    (root, bin)
}

/// The float values of an accessor, in order.
fn floats(root: &json::Root, bin: &[u8], accessor: json::Index<json::Accessor>) -> Vec<f32> {
    let a = &root.accessors[accessor.value()];
    let view = &root.buffer_views[a.buffer_view.unwrap().value()];
    let start = view.byte_offset.map_or(0, |o| o.0 as usize);
    let width = match a.type_.as_ref().unwrap() {
        json::accessor::Type::Scalar => 1,
        json::accessor::Type::Vec3 => 3,
        other => panic!("{other:?}"),
    };
    (0..a.count.0 as usize * width)
        .map(|i| f32::from_le_bytes(bin[start + 4 * i..start + 4 * i + 4].try_into().unwrap()))
        .collect()
}

/// The node named `name`.
fn node(root: &json::Root, name: &str) -> json::Index<json::Node> {
    let at = root
        .nodes
        .iter()
        .position(|n| n.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no node {name}"));
    json::Index::new(at as u32)
}

/// The times and translations animating `node`.
fn track(root: &json::Root, bin: &[u8], node: json::Index<json::Node>) -> (Vec<f32>, Vec<f32>) {
    let animation = &root.animations[0];
    let channel = animation
        .channels
        .iter()
        .find(|c| c.target.node == node)
        .expect("the node is animated");
    let sampler = &animation.samplers[channel.sampler.value()];
    (
        floats(root, bin, sampler.input),
        floats(root, bin, sampler.output),
    )
}

#[test]
fn a_piece_exports_as_a_valid_gltf_whose_joints_and_keys_move_as_the_data_say() {
    let dir = tempfile::tempdir().unwrap();
    let root_dir = mozart_corpus(dir.path());
    let r = root_dir.to_str().unwrap();
    let piece = "mozart_k265_var1_hands";
    let glb = dir.path().join("piece.glb");
    let g = glb.to_str().unwrap();
    let mut export = vec!["export", "gltf", "--dataset", r, "--piece", piece];
    export.extend([
        "--motion", "captured", "--motion", "truth", "--out", g, "--json",
    ]);
    let out = tipiano(&export);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["joints"], 84);
    assert_eq!(summary["motions"][1], "ground truth");

    // The Khronos validator: no errors, no warnings.
    if let Some(node) = node_with("gltf-validator") {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scene/js/validate_gltf.mjs");
        let run = std::process::Command::new(node)
            .arg(script)
            .arg(&glb)
            .output()
            .unwrap();
        assert!(run.status.success(), "{}", stderr(&run));
        let issues: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(issues["numErrors"], 0, "{issues}");
        assert_eq!(issues["numWarnings"], 0, "{issues}");
    }

    let (root, bin) = read_glb(&glb);
    let dataset = Dataset::open(&root_dir).unwrap();
    // Every joint of both hands of both motions, every key of both keyboards.
    let names: Vec<&str> = root
        .nodes
        .iter()
        .filter_map(|n| n.name.as_deref())
        .collect();
    assert_eq!(
        names.iter().filter(|n| n.ends_with("_tip")).count(),
        2 * 2 * 5
    );
    assert_eq!(
        names.iter().filter(|n| n.contains(": key ")).count(),
        2 * 88
    );
    assert_eq!(root.skins.len(), 4);

    // A joint's track is the motion's, frame by frame, in glTF's Y-up frame; the truth's
    // stands `BESIDE_M` behind along X.
    let captured =
        motion::read(&MotionSource::Captured.path(&dataset, &PieceId::new(piece).unwrap()))
            .unwrap();
    let truth =
        motion::read(&MotionSource::Truth.path(&dataset, &PieceId::new(piece).unwrap())).unwrap();
    let tip = Joint::tip(data_schema::Finger::Index);
    let (times, front) = track(&root, &bin, node(&root, "left_index_tip"));
    assert_eq!(times.len(), captured.n_frames());
    let fps = dataset.info().fps;
    assert!((times[600] as f64 - 600.0 * f64::from(fps.den) / f64::from(fps.num)).abs() < 1e-4);
    let names_back: Vec<usize> = root
        .nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| n.name.as_deref() == Some("left_index_tip"))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(names_back.len(), 2);
    let (_, back) = track(&root, &bin, json::Index::new(names_back[1] as u32));
    for t in [0, 600, captured.n_frames() - 1] {
        let p = captured.position(Hand::Left, t, tip).unwrap();
        assert_eq!(&front[3 * t..3 * t + 3], &[p.x, p.z, -p.y], "frame {t}");
        let q = truth.position(Hand::Left, t, tip).unwrap();
        let beside = scene::gltf::BESIDE_M;
        let expected = [q.x + beside, q.z, -q.y];
        for (a, b) in back[3 * t..3 * t + 3].iter().zip(expected) {
            assert!((a - b).abs() < 1e-6, "frame {t}: {a} against {b}");
        }
    }

    // A key is down by its travel from its note's onset to its release, up before and after.
    let all = notes::read(&dataset.notes_path()).unwrap();
    let note = all
        .iter()
        .max_by(|a, b| (a.offset_s - a.onset_s).total_cmp(&(b.offset_s - b.onset_s)))
        .unwrap();
    let travel = dataset.piano().unwrap().keyboard().key(note.key).travel;
    let name = format!("captured motion: key {}", note.key.name());
    let (times, heights) = track(&root, &bin, node(&root, &name));
    let height_at = |t: f64| {
        let i = times.iter().rposition(|&s| s as f64 <= t).unwrap();
        heights[3 * i + 1]
    };
    let mid = (note.onset_s + note.offset_s) / 2.0;
    assert!((height_at(mid) + travel).abs() < 1e-6, "{}", height_at(mid));
    let sounding = |t: f64| {
        all.iter()
            .any(|n| n.key == note.key && n.onset_s <= t && t < n.offset_s)
    };
    for t in [note.onset_s - 0.01, note.offset_s + 0.01] {
        if !sounding(t) {
            assert_eq!(height_at(t.max(0.0)), 0.0, "{t} s");
        }
    }

    // Three motions, an unknown piece, a missing motion: refused by name, nothing written.
    let refused = dir.path().join("refused.glb");
    let f = refused.to_str().unwrap();
    let mut three = vec![
        "export",
        "gltf",
        "--dataset",
        r,
        "--piece",
        piece,
        "--out",
        f,
    ];
    three.extend([
        "--motion", "captured", "--motion", "truth", "--motion", "truth",
    ]);
    assert_fails(&tipiano(&three), 1, &["one or two motions"]);
    let unknown = [
        "export",
        "gltf",
        "--dataset",
        r,
        "--piece",
        "nocturne",
        "--out",
        f,
    ];
    assert_fails(&tipiano(&unknown), 1, &["metadata.csv", "nocturne"]);
    // A folder of motion without the piece's file.
    let missing = dir.path().join("nowhere");
    std::fs::create_dir(&missing).unwrap();
    let m = missing.to_str().unwrap();
    let absent = [
        "export",
        "gltf",
        "--dataset",
        r,
        "--piece",
        piece,
        "--motion",
        m,
        "--out",
        f,
    ];
    assert_fails(&tipiano(&absent), 1, &["nowhere"]);
    assert!(!refused.exists());
}
