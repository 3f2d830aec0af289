//! `tipiano annot`: extraction against the simulated truth, review files and their safe
//! re-import (validation, audit log, conflicts, kappa, a process killed mid-apply), gesture
//! boundaries, the per-frame matrix.

use crate::common::{accept_blank_rows, assert_fails, stderr, stdout, tipiano};
use data_schema::Hand;
use data_schema::dataset::Dataset;
use data_schema::durable::lock::WriteLock;
use data_schema::tables::fingering::{self, Source};
use data_schema::tables::frame_fingering;
use data_schema::tables::notes;
use std::path::Path;
use std::process::Command;

/// A 4-piece simulated corpus with the FürElise-like capture noise, extracted once.
fn extracted_corpus(dir: &Path) -> std::path::PathBuf {
    let root = dir.join("sim");
    let out = tipiano(&[
        "corpus",
        "generate",
        "--out",
        root.to_str().unwrap(),
        "--pieces",
        "4",
        "--seed",
        "3",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = tipiano(&[
        "annot",
        "extract",
        "--dataset",
        root.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    root
}

/// [`extracted_corpus`] with a review file `q.csv` of its `max` most doubtful notes, every
/// row decided: the note's own hand where the proposal is the other's, `ok` on the rest.
fn queued_corpus(dir: &Path, max: usize) -> (std::path::PathBuf, std::path::PathBuf) {
    let root = extracted_corpus(dir);
    let queue = dir.join("q.csv");
    let out = tipiano(&[
        "annot",
        "queue",
        "--dataset",
        root.to_str().unwrap(),
        "--out",
        queue.to_str().unwrap(),
        "--max",
        &max.to_string(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    give_the_notes_own_hand(&root, &queue);
    accept_blank_rows(&queue);
    (root, queue)
}

/// Fills in `hand` and `finger` on the rows of the review file `queue` whose proposal is a
/// finger of the other hand than the note's (`notes.parquet`), as a reviewer must: `apply`
/// refuses to record an acceptance of such a proposal.
fn give_the_notes_own_hand(root: &Path, queue: &Path) {
    let dataset = Dataset::open(root).unwrap();
    let hands: std::collections::HashMap<(String, String), Hand> =
        notes::read(&dataset.notes_path())
            .unwrap()
            .into_iter()
            .filter_map(|n| Some(((n.piece_id.to_string(), n.note_id.to_string()), n.hand?)))
            .collect();
    let mut reader = csv::Reader::from_path(queue).unwrap();
    let header = reader.headers().unwrap().clone();
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (piece, note, proposed, finger) = (
        at("piece_id"),
        at("note_id"),
        at("proposed_hand"),
        at("proposed_finger"),
    );
    let mut rows: Vec<Vec<String>> = Vec::new();
    for record in reader.records() {
        let mut row: Vec<String> = record.unwrap().iter().map(str::to_string).collect();
        if let Some(hand) = hands.get(&(row[piece].clone(), row[note].clone()))
            && row[proposed] != hand.letter()
        {
            row[at("hand")] = hand.letter().to_string();
            row[at("finger")] = row[finger].clone();
        }
        rows.push(row);
    }
    let mut writer = csv::Writer::from_path(queue).unwrap();
    writer.write_record(&header).unwrap();
    for row in rows {
        writer.write_record(&row).unwrap();
    }
    writer.flush().unwrap();
}

/// The FürElise fixture release imported into `dir/fe` (zero-padded piece ids, as the
/// release names them), extracted, and every note queued into `dir/q.csv`.
fn queued_furelise_fixture(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let root = dir.join("fe");
    let fixture = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/furelise/release");
    let r = root.to_str().unwrap();
    let import = tipiano(&[
        "import",
        "furelise",
        fixture.to_str().unwrap(),
        "--out",
        r,
        "--period",
        "Romantic",
        "--difficulty",
        "5",
    ]);
    assert!(import.status.success(), "{}", stderr(&import));
    let out = tipiano(&["annot", "extract", "--dataset", r]);
    assert!(out.status.success(), "{}", stderr(&out));
    let queue = dir.join("q.csv");
    let q = queue.to_str().unwrap();
    let out = tipiano(&[
        "annot",
        "queue",
        "--dataset",
        r,
        "--out",
        q,
        "--below",
        "1.01",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    (root, queue)
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn extraction_meets_its_accuracy_goal_and_keeps_reviewed_notes() {
    let dir = tempfile::tempdir().unwrap();
    let root = extracted_corpus(dir.path());
    let r = root.to_str().unwrap();
    let report = json(&tipiano(&["annot", "extract", "--dataset", r, "--json"]));
    let accuracy = report["accuracy"].as_f64().unwrap();
    assert!(accuracy >= 0.95, "accuracy {accuracy}");
    let hand = &report["scores"]["hand"];
    assert!(hand["right"].as_f64().unwrap() / hand["notes"].as_f64().unwrap() > 0.99);
    // The reliability table: the most confident bin is more often right than the least.
    let bins = report["scores"]["reliability"].as_array().unwrap();
    let acc = |b: &serde_json::Value| {
        b["count"]["right"].as_f64().unwrap() / b["count"]["notes"].as_f64().unwrap()
    };
    assert!(acc(bins.last().unwrap()) > acc(&bins[0]) + 0.1, "{bins:?}");

    // A reviewer's row survives a rerun exactly, even when it disagrees with the rules.
    let dataset = Dataset::open(&root).unwrap();
    let mut rows = fingering::read(&dataset.fingering_path()).unwrap();
    let target = rows.iter().position(|r| r.code.get() == 7).unwrap();
    rows[target].code = data_schema::FingeringCode::new(9).unwrap();
    rows[target].source = Source::Human;
    rows[target].reviewer = Some("clara".into());
    rows[target].pass = Some(fingering::ReviewPass::R1);
    rows[target].reviewed_at = Some(data_schema::Timestamp::parse("2026-12-13T10:00:00Z").unwrap());
    rows[target].confidence = 1.0;
    fingering::write(&dataset.fingering_path(), &rows).unwrap();
    let report = json(&tipiano(&["annot", "extract", "--dataset", r, "--json"]));
    assert_eq!(report["merge"]["kept_human"], 1);
    let after = fingering::read(&dataset.fingering_path()).unwrap();
    let kept = after
        .iter()
        .find(|a| a.piece_id == rows[target].piece_id && a.note_id == rows[target].note_id)
        .unwrap();
    assert_eq!(kept, &rows[target]);
}

#[test]
fn a_review_round_trip_validates_records_and_measures_agreement() {
    let dir = tempfile::tempdir().unwrap();
    let root = extracted_corpus(dir.path());
    let r = root.to_str().unwrap();
    let queue = dir.path().join("r1.csv");
    let q = queue.to_str().unwrap();
    let out = tipiano(&["annot", "queue", "--dataset", r, "--out", q, "--max", "20"]);
    assert!(out.status.success(), "{}", stderr(&out));
    // Never replaces a file that may hold a reviewer's work.
    let again = tipiano(&["annot", "queue", "--dataset", r, "--out", q]);
    assert_fails(&again, 1, &["already exists"]);

    let text = std::fs::read_to_string(&queue).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader.headers().unwrap().clone();
    assert_eq!(&header[0], "priority");
    assert_eq!(&header[18], "checksum");
    let records: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(records.len(), 20);
    let confidences: Vec<f64> = records.iter().map(|r| r[10].parse().unwrap()).collect();
    assert!(
        confidences.windows(2).all(|w| w[0] <= w[1]),
        "highest expected error first"
    );
    // Each row's picture exists, is SVG, and names the sounding key (bold) and its neighbours.
    for rec in &records {
        let svg = std::fs::read_to_string(dir.path().join(&rec[14])).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("</svg>"));
        let key = data_schema::Key::new(rec[6].parse::<i64>().unwrap()).unwrap();
        assert_eq!(key.name(), &rec[5]);
        assert!(
            svg.contains(&format!(
                r##"font-weight="bold" fill="#000">{}</text>"##,
                &rec[5]
            )),
            "{}",
            &rec[5]
        );
        for near in [key.up(), key.down()].into_iter().flatten() {
            assert!(
                svg.contains(&format!(">{}</text>", near.name())),
                "{}",
                near.name()
            );
        }
        // A legend, the confidence as the file has it, and the runner-up always drawn (its
        // ring, or said to be missing from the capture at this frame).
        assert!(svg.contains("the note's key") && svg.contains("below the white key tops"));
        assert!(
            svg.contains(&format!("(confidence {})", &rec[10])),
            "{}",
            &rec[10]
        );
        if !rec[9].is_empty() {
            assert!(
                svg.contains(r##"stroke="#ef6c00""##)
                    || svg.contains(&format!("runner-up {}: not captured", &rec[9])),
                "runner-up {} not drawn",
                &rec[9]
            );
        }
    }
    // The least confident notes read as the numbers they are, not all 0.000.
    assert!(records.iter().any(|r| &r[10] != "0.000"), "{records:?}");
    // The notes sounding around a queued one are marked with their fingers.
    let marked = records
        .iter()
        .filter(|rec| {
            let svg = std::fs::read_to_string(dir.path().join(&rec[14])).unwrap();
            svg.contains(r##"fill="#6a1b9a">L"##) || svg.contains(r##"fill="#6a1b9a">R"##)
        })
        .count();
    assert!(
        marked > 10,
        "{marked} of 20 pictures mark the notes around theirs"
    );
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let write = |path: &Path, edit: &dyn Fn(usize, &mut Vec<String>)| {
        let mut w = csv::Writer::from_path(path).unwrap();
        w.write_record(&header).unwrap();
        for (i, rec) in records.iter().enumerate() {
            let mut cells: Vec<String> = rec.iter().map(String::from).collect();
            edit(i, &mut cells);
            w.write_record(&cells).unwrap();
        }
        w.flush().unwrap();
    };

    // Invalid rows: all listed with line numbers, nothing applied.
    let bad = dir.path().join("bad.csv");
    write(&bad, &|i, cells| match i {
        0 => cells[col("finger")] = "11".into(),
        1 => cells[col("hand")] = "X".into(),
        2 => cells[col("proposed_finger")] = "5".into(),
        3 => cells[col("note_id")] = "999999".into(),
        4 => {
            let t: f64 = cells[col("onset_s")].parse().unwrap();
            cells[col("onset_s")] = format!("{:.3}", t + 1.0);
        }
        _ => {}
    });
    let before = std::fs::read(Dataset::open(&root).unwrap().fingering_path()).unwrap();
    let out = tipiano(&[
        "annot",
        "apply",
        bad.to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "ann",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    for expected in [
        "line 2, field `finger`: 11 is not a finger",
        "line 3, field `hand`: `X` is not a hand",
        "line 4, field `checksum`: the row's piece_id, note_id, proposed_hand or proposed_finger",
        "line 5, field `note_id`: note 999999",
        "line 6, field `onset_s`:",
        "5 problem(s), nothing applied",
    ] {
        assert!(err.contains(expected), "missing `{expected}` in:\n{err}");
    }
    let dataset = Dataset::open(&root).unwrap();
    assert_eq!(std::fs::read(dataset.fingering_path()).unwrap(), before);
    assert!(!dataset.audit_path().exists());

    // Ann accepts all but the first two (changed, the second written with its hand as the
    // file's `runner_up` column writes fingers: `R3`); Ben agrees except on the first.
    let finger_other = |cells: &mut Vec<String>| {
        let f: u8 = cells[col("proposed_finger")].parse().unwrap();
        cells[col("finger")] = (f % 5 + 1).to_string();
    };
    let ann = dir.path().join("ann.csv");
    write(&ann, &|i, cells| {
        cells[col("finger")] = "ok".into();
        if i < 2 {
            finger_other(cells)
        }
        if i == 1 {
            let hand = cells[col("proposed_hand")].clone();
            cells[col("finger")] = format!("{hand}{}", cells[col("finger")]);
        }
        // Her spreadsheet of another locale rewrote two times: a decimal comma, and the
        // point read as a thousands separator and dropped.
        if i == 5 {
            cells[col("onset_s")] = cells[col("onset_s")].replace('.', ",");
        }
        if i == 6 {
            cells[col("onset_s")] = cells[col("onset_s")].replace('.', "");
        }
    });
    let ben = dir.path().join("ben.csv");
    write(&ben, &|i, cells| {
        cells[col("finger")] = "ok".into();
        if i == 1 {
            finger_other(cells)
        }
    });
    // Ben's spreadsheet saves with semicolons (a European locale): read the same.
    let comma = std::fs::read_to_string(&ben).unwrap();
    let mut semicolons = csv::WriterBuilder::new()
        .delimiter(b';')
        .from_writer(Vec::new());
    for rec in csv::Reader::from_reader(comma.as_bytes()).records() {
        semicolons.write_record(&rec.unwrap()).unwrap();
    }
    let body = String::from_utf8(semicolons.into_inner().unwrap()).unwrap();
    let header_line = header.iter().collect::<Vec<_>>().join(";");
    std::fs::write(&ben, format!("{header_line}\n{body}")).unwrap();
    let at = ["--at", "2026-12-13T09:00:00Z"];
    let applied = |file: &Path, who: &str| {
        let mut args = vec![
            "annot",
            "apply",
            file.to_str().unwrap(),
            "--dataset",
            r,
            "--reviewer",
            who,
            "--json",
        ];
        args.extend(at);
        json(&tipiano(&args))
    };
    let a = applied(&ann, "ann");
    assert_eq!(
        (a["accepted"].as_u64(), a["changed"].as_u64()),
        (Some(18), Some(2))
    );
    assert_eq!(a["onsets_of_another_locale"], 2, "{a}");
    // `--check` says what Ben's file would do, and writes nothing of it.
    let files =
        |d: &Dataset| [d.fingering_path(), d.audit_path()].map(|p| std::fs::read(p).unwrap());
    let unchecked = files(&dataset);
    let ben_args = [
        "annot",
        "apply",
        ben.to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "ben",
        "--check",
    ];
    let out = tipiano(&ben_args);
    assert!(stdout(&out).starts_with("checked "), "{}", stdout(&out));
    assert!(stdout(&out).contains("19 agreed with another reviewer, 1 conflicts"));
    assert!(stdout(&out).contains("nothing applied"));
    let checked = json(&tipiano(&[&ben_args[..], &["--json"]].concat()));
    assert_eq!(files(&dataset), unchecked);
    let b = applied(&ben, "ben");
    assert_eq!(checked, b);
    assert_eq!(
        (b["agreed"].as_u64(), b["conflicts"].as_u64()),
        (Some(19), Some(1))
    );
    // Applying the same file again changes nothing.
    assert_eq!(applied(&ann, "ann")["repeated"].as_u64(), Some(20));

    let s = json(&tipiano(&["annot", "status", "--dataset", r, "--json"]));
    assert_eq!(s["total"]["reviewed"]["r1"], 20);
    assert_eq!(s["total"]["conflicts"], 1);
    assert_eq!(s["doubly_reviewed"], 20);
    // 19 of 20 agree; kappa from the categories actually used, recomputed here.
    let conflicts = s["conflicts"].as_array().unwrap();
    assert_eq!(conflicts.len(), 1);
    assert_eq!(
        conflicts[0]["note_id"].as_u64().unwrap(),
        records[0][col("note_id")].parse::<u64>().unwrap()
    );
    let kappa = s["kappa"].as_f64().unwrap();
    assert!(kappa > 0.85 && kappa < 1.0, "{kappa}");
    let audit = std::fs::read_to_string(dataset.audit_path()).unwrap();
    assert_eq!(
        audit.lines().filter(|l| l.contains("\"commit\"")).count(),
        2
    );
    let rows = fingering::read(&dataset.fingering_path()).unwrap();
    let human = rows.iter().filter(|r| r.source == Source::Human).count();
    assert_eq!(human, 20);

    // The second pass puts the disputed note first; a decision there settles it.
    let r2 = dir.path().join("r2.csv");
    let out = tipiano(&[
        "annot",
        "queue",
        "--dataset",
        r,
        "--out",
        r2.to_str().unwrap(),
        "--pass",
        "r2",
        "--max",
        "3",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    accept_blank_rows(&r2);
    let text = std::fs::read_to_string(&r2).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let first = reader.records().next().unwrap().unwrap();
    assert_eq!(&first[col("note_id")], &records[0][col("note_id")]);
    assert_eq!(&first[col("reason")], "reviewers-disagree");
    let mut args = vec![
        "annot",
        "apply",
        r2.to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "cleo",
        "--pass",
        "r2",
        "--json",
    ];
    args.extend(at);
    let c = json(&tipiano(&args));
    assert_eq!(c["rows"], 3);
    let s = json(&tipiano(&["annot", "status", "--dataset", r, "--json"]));
    assert_eq!(s["total"]["conflicts"], 0);
    assert!(s["conflicts"].as_array().unwrap().is_empty());
    assert_eq!(s["total"]["reviewed"]["r2"], 3);
    assert!(
        rows.iter()
            .filter(|r| r.source == Source::Human)
            .all(|r| r.reviewer.as_deref() == Some("ann")
                && r.reviewed_at.as_ref().map(|t| t.as_str()) == Some("2026-12-13T09:00:00Z"))
    );
}

#[test]
fn a_half_reviewed_file_records_only_its_decisions_and_the_unsure_stay_queued() {
    let dir = tempfile::tempdir().unwrap();
    let root = extracted_corpus(dir.path());
    let r = root.to_str().unwrap();
    let queue = dir.path().join("half.csv");
    let q = queue.to_str().unwrap();
    let out = tipiano(&["annot", "queue", "--dataset", r, "--out", q, "--max", "10"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut reader = csv::Reader::from_path(&queue).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let records: Vec<Vec<String>> = reader
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    assert_eq!(records.len(), 10);
    let note = |i: usize| records[i][col("note_id")].parse::<u32>().unwrap();
    let write = |rows: &[Vec<String>]| {
        let mut w = csv::Writer::from_path(&queue).unwrap();
        w.write_record(&header).unwrap();
        for row in rows {
            w.write_record(row).unwrap();
        }
        w.flush().unwrap();
    };
    // Two fingers changed, three accepted, two unsure (one saying why), one blank with a
    // comment, two blank.
    let mut rows = records.clone();
    for (i, row) in rows.iter_mut().enumerate() {
        let proposed: u8 = row[col("proposed_finger")].parse().unwrap();
        match i {
            0 | 1 => row[col("finger")] = (proposed % 5 + 1).to_string(),
            2 => row[col("finger")] = "ok".into(),
            3 => row[col("finger")] = "Ok".into(),
            4 => row[col("finger")] = proposed.to_string(),
            5 => {
                row[col("finger")] = "?".into();
                row[col("comment")] = "can't tell: thumb or 2?".into();
            }
            6 => row[col("finger")] = "?".into(),
            7 => row[col("comment")] = "can't tell".into(),
            _ => {}
        }
    }
    write(&rows);
    let apply = [
        "annot",
        "apply",
        q,
        "--dataset",
        r,
        "--reviewer",
        "ann",
        "--json",
    ];
    // A comment without a decision would be lost: refused, naming the row.
    let dataset = Dataset::open(&root).unwrap();
    let before = std::fs::read(dataset.fingering_path()).unwrap();
    assert_fails(
        &tipiano(&apply),
        1,
        &["line 9, field `finger`: a comment but no decision", "`?`"],
    );
    assert_eq!(std::fs::read(dataset.fingering_path()).unwrap(), before);
    rows[7][col("comment")].clear();
    write(&rows);
    let report = json(&tipiano(&apply));
    let counts: Vec<u64> = ["rows", "changed", "accepted", "unsure", "not_reviewed"]
        .iter()
        .map(|k| report[k].as_u64().unwrap())
        .collect();
    assert_eq!(counts, [10, 2, 3, 2, 3], "{report}");
    let human = |i: usize| {
        fingering::read(&dataset.fingering_path())
            .unwrap()
            .into_iter()
            .find(|f| f.note_id == note(i) && f.piece_id.as_str() == records[i][col("piece_id")])
            .unwrap()
    };
    for i in 0..5 {
        assert_eq!(human(i).source, Source::Human, "row {i}");
    }
    for i in 5..10 {
        let row = human(i);
        assert!(row.source.is_automatic(), "row {i}: {:?}", row.source);
        assert_eq!(row.review, fingering::ReviewState::Queued, "row {i}");
    }
    // The log holds the seven decisions, the unsure ones with their comment.
    let audit = std::fs::read_to_string(dataset.audit_path()).unwrap();
    assert_eq!(audit.matches("\"kind\":\"decision\"").count(), 7, "{audit}");
    assert_eq!(
        audit.matches("\"outcome\":\"unsure\"").count(),
        2,
        "{audit}"
    );
    let s = json(&tipiano(&["annot", "status", "--dataset", r, "--json"]));
    assert_eq!(s["total"]["reviewed"]["r1"], 5, "{s}");
    assert_eq!(s["total"]["unsure"]["r1"], 2, "{s}");
    assert_eq!(s["total"]["queued"], 5, "{s}");
    let comments = s["comments"].as_array().unwrap();
    assert_eq!(comments.len(), 1, "{s}");
    assert_eq!(comments[0]["outcome"], "unsure");
    assert_eq!(comments[0]["note_id"], note(5));
    let table = stdout(&tipiano(&["annot", "status", "--dataset", r]));
    assert!(
        table.contains("can't tell: thumb or 2?") && table.contains("unsure"),
        "{table}"
    );
    // The same file again records nothing new.
    let again = json(&tipiano(&apply));
    assert_eq!(again["repeated"], 7, "{again}");
    assert_eq!(
        std::fs::read_to_string(dataset.audit_path()).unwrap(),
        audit
    );
    // The next queue of the pass starts with exactly the notes not yet given a finger (the
    // most doubtful ten minus the five decided).
    let next = dir.path().join("next.csv");
    let out = tipiano(&[
        "annot",
        "queue",
        "--dataset",
        r,
        "--out",
        next.to_str().unwrap(),
        "--max",
        "10",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut queued: Vec<u32> = csv::Reader::from_path(&next)
        .unwrap()
        .records()
        .map(|r| r.unwrap()[col("note_id")].parse().unwrap())
        .collect();
    queued.truncate(5);
    let mut left: Vec<u32> = (5..10).map(note).collect();
    queued.sort_unstable();
    left.sort_unstable();
    assert_eq!(queued, left);
    // A second reviewer's "unsure" is no finger: kappa counts only notes given two fingers.
    let mut ben = records.clone();
    ben[2][col("finger")] = "?".into();
    ben[3][col("finger")] = "ok".into();
    write(&ben);
    let b = json(&tipiano(&[
        "annot",
        "apply",
        q,
        "--dataset",
        r,
        "--reviewer",
        "ben",
        "--json",
    ]));
    assert_eq!(
        (b["unsure"].as_u64(), b["agreed"].as_u64()),
        (Some(1), Some(1)),
        "{b}"
    );
    let s = json(&tipiano(&["annot", "status", "--dataset", r, "--json"]));
    assert_eq!(s["doubly_reviewed"], 1, "{s}");
    assert_eq!(s["total"]["reviewed"]["r1"], 5, "{s}");
}

#[test]
fn a_killed_apply_leaves_the_old_or_the_new_state() {
    let dir = tempfile::tempdir().unwrap();
    let (root, queue) = queued_corpus(dir.path(), 200);
    let r = root.to_str().unwrap();
    let dataset = Dataset::open(&root).unwrap();
    let pristine = dir.path().join("pristine.parquet");
    std::fs::copy(dataset.fingering_path(), &pristine).unwrap();
    let old = std::fs::read(&pristine).unwrap();
    let mut saw = [0usize; 2];
    for attempt in 0..12u64 {
        std::fs::copy(&pristine, dataset.fingering_path()).unwrap();
        let _ = std::fs::remove_file(dataset.audit_path());
        let mut child = Command::new(env!("CARGO_BIN_EXE_tipiano"))
            .args([
                "annot",
                "apply",
                queue.to_str().unwrap(),
                "--dataset",
                r,
                "--reviewer",
                "kim",
            ])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Spread the kill over the whole run (it takes a few hundred milliseconds).
        std::thread::sleep(std::time::Duration::from_millis(attempt * 40));
        let _ = child.kill();
        let _ = child.wait();
        // Whatever state the kill left, `status` settles it, then the dataset is whole.
        let s = tipiano(&["annot", "status", "--dataset", r, "--json"]);
        assert!(s.status.success(), "{}", stderr(&s));
        let s: serde_json::Value = serde_json::from_slice(&s.stdout).unwrap();
        let rows = fingering::read(&dataset.fingering_path()).unwrap();
        let human = rows.iter().filter(|r| r.source == Source::Human).count();
        let reviewed = s["total"]["reviewed"]["r1"].as_u64().unwrap() as usize;
        if human == 0 {
            assert_eq!(
                std::fs::read(dataset.fingering_path()).unwrap(),
                old,
                "attempt {attempt}"
            );
            assert_eq!(
                reviewed, 0,
                "attempt {attempt}: the log counts an aborted batch"
            );
            saw[0] += 1;
        } else {
            assert_eq!(human, 200, "attempt {attempt}: a partly applied file");
            assert_eq!(reviewed, 200, "attempt {attempt}");
            saw[1] += 1;
        }
    }
    assert!(
        saw[0] > 0 && saw[1] > 0,
        "kills hit both before and after the commit: {saw:?}"
    );
    // A kill between the temporary file and its rename leaves the temporary file; the next
    // run that writes the table sweeps it (its maker's process is gone), and nothing else.
    std::fs::copy(&pristine, dataset.fingering_path()).unwrap();
    let _ = std::fs::remove_file(dataset.audit_path());
    let done = tipiano(&[
        "annot",
        "apply",
        queue.to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "kim",
    ]);
    assert!(done.status.success(), "{}", stderr(&done));
    let left: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "leftovers after the next apply: {left:?}");
}

#[test]
fn a_second_writer_is_refused_while_one_changes_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let (root, queue) = queued_corpus(dir.path(), 200);
    let r = root.to_str().unwrap();
    let dataset = Dataset::open(&root).unwrap();
    let before = std::fs::read(dataset.fingering_path()).unwrap();
    let apply = [
        "annot",
        "apply",
        queue.to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "kim",
    ];
    {
        // As a running `apply` would hold it.
        let _held = WriteLock::acquire(&dataset, "tipiano annot apply").unwrap();
        // Readers are not writers: they read while a writer works, and wait only for its
        // commit (which this holder never starts).
        let check = [&apply[..], &["--check"]].concat();
        for args in [&["annot", "status", "--dataset", r][..], &check] {
            let out = tipiano(args);
            assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        }
        for (args, command) in [
            (&apply[..], "tipiano annot apply"),
            (
                &["annot", "extract", "--dataset", r][..],
                "tipiano annot extract",
            ),
            (
                &["annot", "boundaries", "--dataset", r][..],
                "tipiano annot boundaries",
            ),
        ] {
            assert_fails(
                &tipiano(args),
                1,
                &[
                    ".tipiano.lock",
                    "`tipiano annot apply` (process",
                    "is changing this dataset",
                    &format!("run `{command}` again when it has finished"),
                ],
            );
        }
        assert_eq!(std::fs::read(dataset.fingering_path()).unwrap(), before);
        assert!(!dataset.audit_path().exists(), "nothing was logged");
    }
    // Released: the same apply goes through.
    let out = tipiano(&apply);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_ne!(std::fs::read(dataset.fingering_path()).unwrap(), before);
}

#[test]
fn boundaries_and_frames_come_from_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let root = extracted_corpus(dir.path());
    let r = root.to_str().unwrap();
    let b = json(&tipiano(&["annot", "boundaries", "--dataset", r, "--json"]));
    assert!(b["f1"].as_f64().unwrap() > 0.9, "{b}");
    let out = tipiano(&["annot", "frames", "--dataset", r, "--source", "truth"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("4 pieces"));
    // Every note's key holds its true finger over the frames it sounds.
    let dataset = Dataset::open(&root).unwrap();
    let truth = fingering::chosen(&dataset, fingering::Choice::Truth).unwrap();
    let fps = dataset.info().fps;
    let all = notes::read(&dataset.notes_path()).unwrap();
    let piece = all[0].piece_id.clone();
    let f = frame_fingering::read(&dataset.frames_path(&piece)).unwrap();
    let mut checked = 0;
    for n in all.iter().filter(|n| n.piece_id == piece) {
        let frame = fps.frame_at_or_after(n.onset_s) as usize;
        let later_same_key = all.iter().any(|m| {
            m.piece_id == piece && m.key == n.key && m.onset_s > n.onset_s && m.onset_s < n.offset_s
        });
        if frame < f.rows.len() && fps.time_of(frame as u32) < n.offset_s && !later_same_key {
            assert_eq!(
                f.rows[frame][n.key.index()],
                truth.get(&piece, n.note_id).unwrap()
            );
            checked += 1;
        }
    }
    assert!(checked > 100);
}

#[test]
fn a_review_file_gone_wrong_shows_its_first_problems_and_counts_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let (root, queue) = queued_corpus(dir.path(), 40);
    let r = root.to_str().unwrap();
    let text = std::fs::read_to_string(&queue).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // Every row's note id garbled, and one row cut short (its last three cells gone).
    for line in &mut lines[1..] {
        let mut cells: Vec<&str> = line.split(',').collect();
        cells[2] = "x";
        *line = cells.join(",");
    }
    let cut = lines[5].rsplitn(4, ',').last().unwrap().to_string();
    lines[5] = cut;
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let before = std::fs::read(Dataset::open(&root).unwrap().fingering_path()).unwrap();
    let out = tipiano(&[
        "annot",
        "apply",
        bad.to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "ann",
    ]);
    let rows = lines.len() - 1;
    assert_fails(
        &out,
        1,
        &[
            &format!("{rows} problem(s), nothing applied"),
            "line 6, field `-`: the row has 16 fields, the header 19",
            &format!("… and {} more", rows - 20),
        ],
    );
    assert_eq!(
        stderr(&out).matches("\n  line ").count(),
        20,
        "{}",
        stderr(&out)
    );
    assert_eq!(
        std::fs::read(Dataset::open(&root).unwrap().fingering_path()).unwrap(),
        before
    );
}

#[test]
fn a_review_file_edited_in_a_real_spreadsheet_program_applies() {
    // A reviewer opens the queue in LibreOffice, fills in cells, saves it as a workbook, and
    // later exports CSV again, as `soffice` does headless here.
    let Some(soffice) = crate::common::spreadsheet() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (root, queue) = queued_furelise_fixture(dir.path());
    let r = root.to_str().unwrap();
    // The reviewer's entries: another finger on the first row, `ok` on the second and third
    // (a comment with a comma on the third), and `?` on the fourth with a comment a
    // spreadsheet would take for a formula.
    let mut reader = csv::Reader::from_path(&queue).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut rows: Vec<Vec<String>> = reader
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[0][col("proposed_finger")], "1");
    rows[0][col("finger")] = "3".into();
    rows[1][col("finger")] = "ok".into();
    rows[2][col("finger")] = "OK".into();
    rows[2][col("comment")] = "thumb under, as in bar 2".into();
    rows[3][col("finger")] = "?".into();
    rows[3][col("comment")] = "'=not a formula".into();
    let mut w = csv::Writer::from_path(&queue).unwrap();
    w.write_record(&header).unwrap();
    for row in &rows {
        w.write_record(row).unwrap();
    }
    w.flush().unwrap();

    let profile = format!(
        "-env:UserInstallation=file://{}/profile",
        dir.path().display()
    );
    let convert = |to: &str, file: &str, outdir: &Path| {
        let out = Command::new(&soffice)
            .args([&profile, "--headless", "--convert-to", to, "--outdir"])
            .arg(outdir)
            .arg(dir.path().join(file))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
    };
    convert("xlsx", "q.csv", dir.path());
    let back = dir.path().join("back");
    convert("csv:Text - txt - csv (StarCalc):44,34,76", "q.xlsx", &back);
    let saved = std::fs::read_to_string(back.join("q.csv")).unwrap();
    // The spreadsheet did change the file: ids and numbers as it writes them.
    assert!(
        saved.lines().nth(1).unwrap().starts_with("1,0,0,0.2,"),
        "{saved}"
    );

    let report = json(&tipiano(&[
        "annot",
        "apply",
        back.join("q.csv").to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "ann",
        "--json",
    ]));
    assert_eq!(
        (report["rows"].as_u64(), report["changed"].as_u64()),
        (Some(4), Some(1))
    );
    assert_eq!(
        (report["accepted"].as_u64(), report["unsure"].as_u64()),
        (Some(2), Some(1))
    );
    let dataset = Dataset::open(&root).unwrap();
    let table = fingering::read(&dataset.fingering_path()).unwrap();
    let first = table
        .iter()
        .find(|f| f.piece_id.as_str() == rows[0][col("piece_id")] && f.note_id == 0)
        .unwrap();
    assert_eq!(first.code.assignment().unwrap().1.number(), 3);
    let log = std::fs::read_to_string(dataset.audit_path()).unwrap();
    assert!(log.contains("thumb under, as in bar 2"), "{log}");
    assert!(log.contains("\"comment\":\"=not a formula\""), "{log}");
}

#[test]
fn a_review_file_that_went_through_a_spreadsheet_still_applies() {
    // Zero-padded piece ids as the FürElise release names them: a spreadsheet saves `000` as
    // `0`, and `apply` maps it back where exactly one piece has that number.
    let dir = tempfile::tempdir().unwrap();
    let (root, queue) = queued_furelise_fixture(dir.path());
    let r = root.to_str().unwrap();
    let text = std::fs::read_to_string(&queue).unwrap();
    assert!(text.contains(",000,") && text.contains(",001,"), "{text}");
    let saved = text
        .replace(",000,", ",0,")
        .replace(",001,", ",1,")
        .replace(",,,,x", ",,ok,,x");
    assert_eq!(
        saved.matches(",,ok,,x").count(),
        4,
        "every row accepted: {saved}"
    );
    let file = dir.path().join("saved.csv");
    std::fs::write(&file, saved).unwrap();
    let report = json(&tipiano(&[
        "annot",
        "apply",
        file.to_str().unwrap(),
        "--dataset",
        r,
        "--reviewer",
        "ann",
        "--json",
    ]));
    assert_eq!(report["rows"], 4);
    assert_eq!(report["accepted"], 4);
    let rows = fingering::read(&Dataset::open(&root).unwrap().fingering_path()).unwrap();
    assert_eq!(rows.iter().filter(|r| r.source == Source::Human).count(), 4);
    assert!(
        rows.iter()
            .all(|r| ["000", "001"].contains(&r.piece_id.as_str()))
    );
}

#[test]
fn a_failed_queue_leaves_no_review_file_or_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let root = extracted_corpus(dir.path());
    let r = root.to_str().unwrap();
    let dataset = Dataset::open(&root).unwrap();
    let fingering_before = std::fs::read(dataset.fingering_path()).unwrap();
    // One piece's motion cut short: its pictures cannot be drawn.
    let motion = root.join("motion/sim-002.parquet");
    let whole = std::fs::read(&motion).unwrap();
    std::fs::write(&motion, &whole[..whole.len() / 2]).unwrap();
    let queue = dir.path().join("q.csv");
    let q = queue.to_str().unwrap();
    let args = ["annot", "queue", "--dataset", r, "--out", q, "--max", "40"];
    let out = tipiano(&args);
    assert_fails(&out, 1, &["sim-002.parquet"]);
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["sim"],
        "a failed queue left files beside the dataset"
    );
    assert_eq!(
        std::fs::read(dataset.fingering_path()).unwrap(),
        fingering_before
    );
    // Mended, the same command runs: nothing of the failed one is in its way.
    std::fs::write(&motion, &whole).unwrap();
    let out = tipiano(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(queue.is_file() && dir.path().join("q_pictures").is_dir());
}
