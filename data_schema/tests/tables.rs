//! Round trips of every table, and the errors a user sees for each kind of bad file.

use data_schema::PieceId;
use data_schema::tables::fingering::{self, NoteFingering, ReviewPass, ReviewState, Source};
use data_schema::tables::metadata::{self, Difficulty, Period, PieceMeta};
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::notes::{self, Note};
use data_schema::tables::splits::{self, Split};
use data_schema::units::FrameRate;
use data_schema::{DataError, Finger, FingeringCode, Hand, Joint, Key, Location};
use glam::Vec3;
use polars::prelude::*;
use std::path::Path;

fn piece(id: &str) -> PieceId {
    PieceId::new(id).unwrap()
}

fn sample_notes() -> Vec<Note> {
    vec![
        Note {
            piece_id: piece("001"),
            note_id: 0,
            onset_s: 0.5,
            offset_s: 0.9,
            key: Key::C4,
            velocity: 64,
            hand: Some(Hand::Right),
        },
        Note {
            piece_id: piece("001"),
            note_id: 1,
            onset_s: 0.5,
            offset_s: 1.5,
            key: Key::A0,
            velocity: 1,
            hand: Some(Hand::Left),
        },
        Note {
            piece_id: piece("002"),
            note_id: 0,
            onset_s: 0.0,
            offset_s: 0.01,
            key: Key::C8,
            velocity: 127,
            hand: None,
        },
    ]
}

/// Writes a hand-made table (as another tool would) to check what the readers say of it.
fn write_raw(path: &Path, columns: Vec<Column>) {
    let mut df = DataFrame::new_infer_height(columns).unwrap();
    ParquetWriter::new(std::fs::File::create(path).unwrap())
        .finish(&mut df)
        .unwrap();
}

fn notes_columns(pitch: Vec<u8>, onset: Vec<f64>, ids: Vec<u32>) -> Vec<Column> {
    let n = pitch.len();
    vec![
        Column::new("piece_id".into(), vec!["001"; n]),
        Column::new("note_id".into(), ids),
        Column::new("onset_s".into(), onset),
        Column::new("offset_s".into(), vec![2.0f64; n]),
        Column::new("pitch".into(), pitch),
        Column::new("velocity".into(), vec![64u8; n]),
        Column::new("hand".into(), vec![Some("R"); n]),
    ]
}

fn assert_error(err: DataError, location: Option<Location>, field: &str, contains: &str) {
    assert_eq!(err.location, location, "{err}");
    assert_eq!(err.field.as_deref(), Some(field), "{err}");
    assert!(
        err.to_string().contains(contains),
        "`{err}` should contain `{contains}`"
    );
}

#[test]
fn notes_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.parquet");
    notes::write(&path, &sample_notes()).unwrap();
    assert_eq!(notes::read(&path).unwrap(), sample_notes());
}

#[test]
fn writing_twice_gives_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.parquet"), dir.path().join("b.parquet"));
    notes::write(&a, &sample_notes()).unwrap();
    notes::write(&b, &sample_notes()).unwrap();
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
}

#[test]
fn bad_notes_are_reported_with_row_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.parquet");

    write_raw(
        &path,
        notes_columns(vec![60, 120], vec![0.0, 1.0], vec![0, 1]),
    );
    let err = notes::read(&path).unwrap_err();
    assert_error(
        err,
        Some(Location::Row(1)),
        "pitch",
        "120 is outside the piano's range 21..=108",
    );

    write_raw(
        &path,
        notes_columns(vec![60, 62], vec![0.0, 3.0], vec![0, 1]),
    );
    assert_error(
        notes::read(&path).unwrap_err(),
        Some(Location::Row(1)),
        "offset_s",
        "is not after the onset 3",
    );

    write_raw(
        &path,
        notes_columns(vec![60, 62], vec![f64::NAN, 1.0], vec![0, 1]),
    );
    assert_error(
        notes::read(&path).unwrap_err(),
        Some(Location::Row(0)),
        "onset_s",
        "NaN is not a time",
    );

    write_raw(
        &path,
        notes_columns(vec![60, 62], vec![0.0, 1.0], vec![7, 7]),
    );
    assert_error(
        notes::read(&path).unwrap_err(),
        Some(Location::Row(1)),
        "note_id",
        "appears twice (first at row 0)",
    );

    let mut columns = notes_columns(vec![60], vec![0.0], vec![0]);
    columns.remove(4);
    write_raw(&path, columns);
    assert_error(
        notes::read(&path).unwrap_err(),
        None,
        "pitch",
        "missing column",
    );

    let mut columns = notes_columns(vec![60], vec![0.0], vec![0]);
    columns[4] = Column::new("pitch".into(), vec!["C4"]);
    write_raw(&path, columns);
    assert_error(
        notes::read(&path).unwrap_err(),
        None,
        "pitch",
        "expected an integer column, found str",
    );

    std::fs::write(&path, b"not parquet").unwrap();
    assert!(
        notes::read(&path)
            .unwrap_err()
            .to_string()
            .contains("unreadable")
    );
    let missing = notes::read(&dir.path().join("absent.parquet")).unwrap_err();
    assert!(missing.to_string().contains("absent.parquet"), "{missing}");
}

#[test]
fn notes_written_by_pandas_with_wider_integers_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.parquet");
    let mut columns = notes_columns(vec![60], vec![0.0], vec![0]);
    columns[1] = Column::new("note_id".into(), vec![0i64]);
    columns[4] = Column::new("pitch".into(), vec![60i64]);
    write_raw(&path, columns);
    assert_eq!(notes::read(&path).unwrap()[0].key, Key::C4);
}

#[test]
fn a_file_of_another_table_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fingering.parquet");
    notes::write(&path, &sample_notes()).unwrap();
    let err = fingering::read(&path).unwrap_err();
    assert!(
        err.to_string()
            .contains("holds the `notes` table, expected `fingering`"),
        "{err}"
    );
}

fn sample_fingering() -> Vec<NoteFingering> {
    let base = NoteFingering {
        piece_id: piece("001"),
        note_id: 0,
        code: FingeringCode::of(Hand::Right, Finger::Thumb),
        confidence: 0.75,
        source: Source::Rule,
        review: ReviewState::Queued,
        runner_up: Some(FingeringCode::of(Hand::Right, Finger::Index)),
        reason: Some("two-tips-close".into()),
        reviewer: None,
        pass: None,
        reviewed_at: None,
    };
    let human = NoteFingering {
        note_id: 1,
        code: FingeringCode::of(Hand::Left, Finger::Pinky),
        confidence: 1.0,
        source: Source::Human,
        review: ReviewState::Reviewed,
        runner_up: None,
        reason: None,
        reviewer: Some("Clara".into()),
        pass: Some(ReviewPass::R2),
        reviewed_at: Some(data_schema::Timestamp::parse("2026-12-12T09:30:00Z").unwrap()),
        ..base.clone()
    };
    vec![base, human]
}

#[test]
fn fingering_round_trips_and_refuses_finger_11() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fingering.parquet");
    fingering::write(&path, &sample_fingering()).unwrap();
    assert_eq!(fingering::read(&path).unwrap(), sample_fingering());

    let columns = |code: u8, source: &str, reviewer: Option<&str>| {
        vec![
            Column::new("piece_id".into(), ["001"]),
            Column::new("note_id".into(), [0u32]),
            Column::new("code".into(), [code]),
            Column::new("confidence".into(), [1.0f32]),
            Column::new("source".into(), [source]),
            Column::new("review".into(), ["reviewed"]),
            Column::new("runner_up".into(), [None::<u8>]),
            Column::new("reason".into(), [None::<&str>]),
            Column::new("reviewer".into(), [reviewer]),
            Column::new("pass".into(), [Some("r1")]),
            Column::new("reviewed_at".into(), [Some("2026-12-12T09:30:00Z")]),
        ]
    };
    write_raw(&path, columns(11, "rule", None));
    assert_error(
        fingering::read(&path).unwrap_err(),
        Some(Location::Row(0)),
        "code",
        "11 is not a fingering code 0..=10",
    );
    write_raw(&path, columns(3, "robot", None));
    assert_error(
        fingering::read(&path).unwrap_err(),
        Some(Location::Row(0)),
        "source",
        "`robot` is not truth",
    );
    write_raw(&path, columns(3, "human", None));
    assert_error(
        fingering::read(&path).unwrap_err(),
        Some(Location::Row(0)),
        "reviewer",
        "must say who reviewed it",
    );
    write_raw(&path, columns(3, "human", Some("Clara")));
    assert_eq!(
        fingering::read(&path).unwrap()[0].reviewer.as_deref(),
        Some("Clara")
    );
    // A review time is checked on read: a spreadsheet's "12/12/2026 09:30" is not one.
    let mut local_time = columns(3, "human", Some("Clara"));
    local_time[10] = Column::new("reviewed_at".into(), [Some("12/12/2026 09:30")]);
    write_raw(&path, local_time);
    assert_error(
        fingering::read(&path).unwrap_err(),
        Some(Location::Row(0)),
        "reviewed_at",
        "is not an ISO 8601 UTC time",
    );
}

fn sample_motion(joints: Vec<Joint>, n: usize) -> Motion {
    let make = |hand: f32| {
        (0..n)
            .flat_map(|f| {
                joints
                    .iter()
                    .map(move |j| Vec3::new(hand, f as f32 * 0.001, j.index() as f32 * 0.01))
            })
            .collect::<Vec<_>>()
    };
    Motion::new(joints.clone(), make(-1.0), make(1.0)).unwrap()
}

#[test]
fn motion_round_trips_with_all_joints_and_with_fingertips_only() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("001.parquet");
    for joints in [
        Joint::all().collect::<Vec<_>>(),
        Joint::fingertips().to_vec(),
    ] {
        let motion = sample_motion(joints, 50);
        motion::write(&path, &motion).unwrap();
        let back = motion::read(&path).unwrap();
        assert_eq!(back, motion);
    }
    let tips = motion::read(&path).unwrap();
    assert_eq!(
        tips.position(Hand::Right, 49, Joint::tip(Finger::Pinky)),
        Some(Vec3::new(1.0, 49.0 * 0.001, 20.0 * 0.01))
    );
    assert_eq!(
        tips.position(Hand::Right, 49, Joint::WRIST),
        None,
        "absent joints stay absent"
    );
}

fn raw_motion(frames: Vec<u32>, hands: Vec<&str>, x: Vec<f32>) -> Vec<Column> {
    let n = frames.len();
    vec![
        Column::new("frame".into(), frames),
        Column::new("hand".into(), hands),
        Column::new("wrist_x".into(), x),
        Column::new("wrist_y".into(), vec![0.0f32; n]),
        Column::new("wrist_z".into(), vec![0.0f32; n]),
    ]
}

#[test]
fn bad_motion_files_are_refused_with_row_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("001.parquet");

    write_raw(
        &path,
        raw_motion(
            vec![0, 1, 0, 1],
            vec!["L", "L", "R", "R"],
            vec![0.0, f32::NAN, 0.0, 0.0],
        ),
    );
    assert_error(
        motion::read(&path).unwrap_err(),
        Some(Location::Row(1)),
        "wrist_x",
        "NaN is not a finite number",
    );

    write_raw(
        &path,
        raw_motion(vec![0, 2, 0, 1], vec!["L", "L", "R", "R"], vec![0.0; 4]),
    );
    assert_error(
        motion::read(&path).unwrap_err(),
        Some(Location::Row(1)),
        "frame",
        "frames must run 0..n without gaps",
    );

    write_raw(
        &path,
        raw_motion(vec![0, 0, 0, 1], vec!["L", "L", "R", "R"], vec![0.0; 4]),
    );
    assert_error(
        motion::read(&path).unwrap_err(),
        Some(Location::Row(1)),
        "frame",
        "frame 0 of the left hand appears twice",
    );

    write_raw(
        &path,
        raw_motion(vec![0, 1, 0], vec!["L", "L", "R"], vec![0.0; 3]),
    );
    assert_error(
        motion::read(&path).unwrap_err(),
        None,
        "hand",
        "2 left-hand rows but 1 right-hand rows",
    );

    write_raw(&path, raw_motion(vec![0, 0], vec!["L", "X"], vec![0.0; 2]));
    assert_error(
        motion::read(&path).unwrap_err(),
        Some(Location::Row(1)),
        "hand",
        "`X` is not L or R",
    );

    let mut columns = raw_motion(vec![0, 0], vec!["L", "R"], vec![0.0; 2]);
    columns.pop();
    write_raw(&path, columns);
    assert_error(
        motion::read(&path).unwrap_err(),
        None,
        "wrist_z",
        "only some of its x/y/z columns",
    );

    let mut columns = raw_motion(vec![0, 0], vec!["L", "R"], vec![0.0; 2]);
    columns.push(Column::new("wirst_x".into(), vec![0.0f32; 2]));
    write_raw(&path, columns);
    assert_error(
        motion::read(&path).unwrap_err(),
        None,
        "wirst_x",
        "unexpected column",
    );

    let mut columns = raw_motion(vec![0, 1, 0, 1], vec!["L", "L", "R", "R"], vec![0.0; 4]);
    columns[0] = Column::new("frame".into(), [Some(0u32), Some(1), None, Some(1)]);
    write_raw(&path, columns);
    assert_error(
        motion::read(&path).unwrap_err(),
        Some(Location::Row(2)),
        "frame",
        "missing value",
    );

    let mut columns = raw_motion(vec![0, 1, 0, 1], vec!["L", "L", "R", "R"], vec![0.0; 4]);
    columns[3] = Column::new("wrist_y".into(), [Some(0.0f32), None, Some(0.0), Some(0.0)]);
    write_raw(&path, columns);
    assert_error(
        motion::read(&path).unwrap_err(),
        Some(Location::Row(1)),
        "wrist_y",
        "missing value",
    );

    // Rows in another order (frame-major, as pandas might write them) read the same.
    write_raw(
        &path,
        raw_motion(
            vec![0, 0, 1, 1],
            vec!["L", "R", "L", "R"],
            vec![1.0, 2.0, 3.0, 4.0],
        ),
    );
    let m = motion::read(&path).unwrap();
    assert_eq!(
        m.position(Hand::Right, 1, Joint::WRIST),
        Some(Vec3::new(4.0, 0.0, 0.0))
    );
    assert_eq!(
        m.position(Hand::Left, 1, Joint::WRIST),
        Some(Vec3::new(3.0, 0.0, 0.0))
    );
}

fn sample_pieces() -> Vec<PieceMeta> {
    vec![PieceMeta {
        piece_id: piece("001"),
        title: "Für Elise, \"Albumblatt\"".into(),
        composer: "Beethoven".into(),
        period: Period::Classical,
        difficulty: Difficulty::new(3).unwrap(),
        pianist_id: "p07".into(),
        duration_s: 156.25,
        n_frames: FrameRate::FURELISE.frames_in(156.25),
    }]
}

#[test]
fn metadata_and_splits_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("metadata.csv");
    metadata::write(&path, &sample_pieces()).unwrap();
    assert_eq!(
        metadata::read(&path, FrameRate::FURELISE).unwrap(),
        sample_pieces()
    );
    let splits_path = dir.path().join("splits.csv");
    let assignment = vec![(piece("001"), Split::Train), (piece("002"), Split::Test)];
    splits::write(&splits_path, &assignment).unwrap();
    assert_eq!(splits::read(&splits_path).unwrap(), assignment);
}

#[test]
fn bad_csv_rows_name_their_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("metadata.csv");
    let header = "piece_id,title,composer,period,difficulty,pianist_id,duration_s,n_frames\n";
    let cases = [
        (
            "001,T,C,Classical,3,p1,10.0,600\n002,T,C,Classical,11,p1,10.0,600\n",
            3,
            "difficulty",
            "11 is not a Henle level",
        ),
        (
            "001,T,C,Rococo,3,p1,10.0,600\n",
            2,
            "period",
            "`Rococo` is not one of",
        ),
        (
            "001,T,C,Classical,3,p1,10.0,602\n",
            2,
            "n_frames",
            "602 frames do not fit 10 s",
        ),
        (
            "001,T,C,Classical,3,p1,ten,600\n",
            2,
            "duration_s",
            "`ten` is not a number of seconds",
        ),
        (
            "001,T,C,Classical,3,p1,10.0,600\n001,T,C,Classical,3,p1,10.0,600\n",
            3,
            "piece_id",
            "appears twice",
        ),
        (
            "001,,C,Classical,3,p1,10.0,600\n",
            2,
            "title",
            "missing value",
        ),
    ];
    for (rows, line, field, message) in cases {
        std::fs::write(&path, format!("{header}{rows}")).unwrap();
        assert_error(
            metadata::read(&path, FrameRate::FURELISE).unwrap_err(),
            Some(Location::Line(line)),
            field,
            message,
        );
    }
    std::fs::write(
        &path,
        "piece_id,title,composer,period,difficulty,pianist,duration_s,n_frames\n",
    )
    .unwrap();
    assert_error(
        metadata::read(&path, FrameRate::FURELISE).unwrap_err(),
        Some(Location::Line(1)),
        "pianist_id",
        "the header lacks column(s) pianist_id",
    );

    let splits_path = dir.path().join("splits.csv");
    std::fs::write(&splits_path, "piece_id,split\n001,train\n002,holdout\n").unwrap();
    assert_error(
        splits::read(&splits_path).unwrap_err(),
        Some(Location::Line(3)),
        "split",
        "`holdout` is not train, val or test",
    );
}
