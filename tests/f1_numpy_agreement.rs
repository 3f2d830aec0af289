//! The numpy baseline of the benchmark (`bench/f1_numpy.py`) and `tipiano metrics f1` must agree
//! exactly on frame-level TP / FP / FN: on a fixture of fingertips scattered over and around the
//! keyboard (key centres, edges, gaps, notches, black keys, heights either side of both
//! thresholds) and notes at random times.

use crate::common::{stderr, stdout, tipiano};
use data_schema::PieceId;
use data_schema::dataset::{DataSource, Dataset, DatasetInfo};
use data_schema::mesh::PianoMesh;
use data_schema::tables::metadata::{self, Difficulty, Period, PieceMeta};
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::notes::{self, Note};
use data_schema::units::FrameRate;
use data_schema::{Joint, Key};
use glam::Vec3;

/// A small deterministic generator (64-bit LCG), so the fixture is the same on every machine.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn write_fixture(dir: &std::path::Path) {
    let fps = FrameRate::FURELISE;
    let dataset = Dataset::create(
        dir,
        DatasetInfo::new("agreement", fps, DataSource::Simulated),
    )
    .unwrap();
    PianoMesh::standard()
        .write_dir(&dataset.piano_dir())
        .unwrap();
    let mut rng = Lcg(7);
    let n_frames = 900u32;
    let mut pieces = Vec::new();
    let mut all_notes = Vec::new();
    for p in 0..3 {
        let id = PieceId::new(&format!("piece{p}")).unwrap();
        let duration = fps.time_of(n_frames) - 1e-4;
        pieces.push(PieceMeta {
            piece_id: id.clone(),
            title: "t".into(),
            composer: "c".into(),
            period: Period::Modern,
            difficulty: Difficulty::new(5).unwrap(),
            pianist_id: "x".into(),
            duration_s: duration,
            n_frames,
        });
        for note_id in 0..400 {
            let onset = f64::from(rng.next()) * (duration - 0.5);
            let key = Key::new((rng.next() * 30.0) as i64 + 30).unwrap();
            all_notes.push(Note {
                piece_id: id.clone(),
                note_id,
                onset_s: onset,
                offset_s: onset + 0.05 + f64::from(rng.next()) * 0.4,
                key,
                velocity: 64,
                hand: None,
            });
        }
        // Tips wander over keys 30..60 (y 0.42–0.84 m), front to back and a little beyond, from
        // 8 mm below the white tops to 20 mm above them.
        let joints = Joint::fingertips().to_vec();
        let mut hand = || -> Vec<Vec3> {
            (0..n_frames as usize * 5)
                .map(|_| {
                    Vec3::new(
                        rng.next() * 0.16 - 0.005,
                        0.42 + rng.next() * 0.42,
                        rng.next() * 0.028 - 0.008,
                    )
                })
                .collect()
        };
        let (left, right) = (hand(), hand());
        motion::write(
            &dataset.motion_path(&id),
            &Motion::new(joints, left, right).unwrap(),
        )
        .unwrap();
    }
    metadata::write(&dataset.metadata_path(), &pieces).unwrap();
    notes::write(&dataset.notes_path(), &all_notes).unwrap();
}

#[test]
fn numpy_baseline_and_tipiano_count_the_same() {
    let Some(python) = crate::common::python_with(&["pyarrow", "numpy"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    write_fixture(dir.path());
    let out = tipiano(&[
        "metrics",
        "f1",
        "--dataset",
        dir.path().to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ours: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let t = &ours["summary"]["both"]["tally"];
    let numpy_out =
        crate::common::run_python(&python, "bench/f1_numpy.py", &[dir.path().as_os_str()]);
    let numpy: serde_json::Value = serde_json::from_str(numpy_out.trim()).unwrap();
    assert!(
        t["tp_detected"].as_u64().unwrap() > 100 && t["fp"].as_u64().unwrap() > 100,
        "a fixture that exercises both: {t}"
    );
    assert_eq!(
        (&t["tp_detected"], &t["fp"], &t["fn_"]),
        (&numpy["tp"], &numpy["fp"], &numpy["fn"]),
        "tipiano {t} vs numpy {numpy}"
    );
}
