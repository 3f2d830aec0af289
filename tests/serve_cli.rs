//! `tipiano annot serve`: the review app over plain HTTP (what it refuses, what it records),
//! and in Debian's Chromium driven by keys only (`scene/js/review_app.mjs`), with the server
//! killed after each of the first ten decisions.

use crate::common::{chromium, node_with, stderr, tipiano};
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::{self, ReviewState, Source};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// A 4-piece simulated corpus, extracted (the one `annot_cli` reviews).
fn extracted(dir: &Path) -> PathBuf {
    let root = dir.join("sim");
    let r = root.to_str().unwrap();
    for args in [
        vec![
            "corpus", "generate", "--out", r, "--pieces", "4", "--seed", "3",
        ],
        vec!["annot", "extract", "--dataset", r],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    root
}

/// `annot serve` for ann on a free port, and the address it printed.
fn serve(root: &Path) -> (Child, String) {
    serve_as(root, "ann")
}

/// [`serve`] for `reviewer`.
fn serve_as(root: &Path, reviewer: &str) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tipiano"))
        .args(["annot", "serve", "--dataset"])
        .arg(root)
        .args(["--reviewer", reviewer, "--port", "0", "--max", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let at = line.find("http://").unwrap_or_else(|| panic!("{line}"));
    let address = line[at + 7..].trim().trim_end_matches('/').to_string();
    (child, address)
}

/// The token a page of the app carries (32 hex digits in its configuration).
fn token_of(page: &str) -> String {
    let at = page.find("\"token\":\"").unwrap() + 9;
    page[at..at + 32].to_string()
}

/// One HTTP/1.1 request to `address`, its status and body.
fn request(
    address: &str,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> (u16, String) {
    let mut stream = TcpStream::connect(address).unwrap();
    let mut text = format!(
        "{method} {path} HTTP/1.1\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    for (name, value) in headers {
        text.push_str(&format!("{name}: {value}\r\n"));
    }
    text.push_str("\r\n");
    text.push_str(body);
    stream.write_all(text.as_bytes()).unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    let status = answer[9..12].parse().unwrap();
    let body = answer
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, body)
}

#[test]
fn the_review_app_records_what_its_own_page_sends_and_refuses_everything_else() {
    let dir = tempfile::tempdir().unwrap();
    let root = extracted(dir.path());
    let dataset = Dataset::open(&root).unwrap();
    let (mut child, address) = serve(&root);
    let own = [("Host", address.as_str())];
    let (status, page) = request(&address, "GET", "/", &own, "");
    assert_eq!(status, 200);
    let token = token_of(&page);
    let (status, queue) = request(&address, "GET", "/api/queue", &own, "");
    assert_eq!(status, 200);
    let queue: serde_json::Value = serde_json::from_str(&queue).unwrap();
    assert_eq!(queue["notes"].as_array().unwrap().len(), 20);
    assert_eq!(queue["progress"]["left"], 20);
    let first = &queue["notes"][0];
    let before = std::fs::read(dataset.fingering_path()).unwrap();
    let origin = format!("http://{address}");
    let decision = r#"{"index": 0, "verdict": "ok", "comment": "clear"}"#;
    // Refused: another origin, no origin, no token, another Host (a rebound name), a path
    // outside the app, a method it does not take.
    for (headers, expected) in [
        (
            vec![
                ("Host", address.as_str()),
                ("Origin", "http://evil.example"),
                ("X-Tipiano-Token", token.as_str()),
            ],
            403,
        ),
        (
            vec![
                ("Host", address.as_str()),
                ("X-Tipiano-Token", token.as_str()),
            ],
            403,
        ),
        (
            vec![("Host", address.as_str()), ("Origin", origin.as_str())],
            403,
        ),
        (
            vec![
                ("Host", address.as_str()),
                ("Origin", origin.as_str()),
                ("X-Tipiano-Token", "0"),
            ],
            403,
        ),
        (
            vec![
                ("Host", "evil.example"),
                ("Origin", "http://evil.example"),
                ("X-Tipiano-Token", token.as_str()),
            ],
            403,
        ),
    ] {
        assert_eq!(
            request(&address, "POST", "/api/decide", &headers, decision).0,
            expected,
            "{headers:?}"
        );
    }
    for path in [
        "/../../etc/passwd",
        "/picture/20",
        "/picture/-1",
        "/view/x",
        "/api/note/999",
    ] {
        assert_eq!(request(&address, "GET", path, &own, "").0, 404, "{path}");
    }
    assert_eq!(
        request(&address, "PUT", "/api/decide", &own, decision).0,
        405
    );
    assert_eq!(
        std::fs::read(dataset.fingering_path()).unwrap(),
        before,
        "nothing refused was recorded"
    );
    assert!(!dataset.audit_path().exists());
    // The page's own request is recorded at once, with its comment; a finger of the note's
    // other hand is refused by name.
    let mine = [
        ("Host", address.as_str()),
        ("Origin", origin.as_str()),
        ("X-Tipiano-Token", token.as_str()),
    ];
    let (status, answer) = request(&address, "POST", "/api/decide", &mine, decision);
    assert_eq!(status, 200, "{answer}");
    assert!(answer.contains("\"outcome\":\"accepted\""), "{answer}");
    // A request the page would never send is refused by what is wrong with it.
    for (body, expected) in [
        ("not json", "not JSON"),
        (
            r#"{"index": 999, "verdict": "ok"}"#,
            "not a note of the queue",
        ),
        (r#"{"index": 1, "verdict": "X9"}"#, "`X9` is not a decision"),
        (r#"{"index": 1, "verdict": "R9"}"#, "`R9` is not a finger"),
        (r#"{"index": 1}"#, "give `ok`, `?` or a finger"),
    ] {
        let (status, answer) = request(&address, "POST", "/api/decide", &mine, body);
        assert_eq!(status, 400, "{body}: {answer}");
        assert!(answer.contains(expected), "{body}: {answer}");
    }
    // A finger of the other hand than notes.parquet gives the note is refused, saying so.
    let second = &queue["notes"][1];
    let hands = data_schema::tables::notes::read(&dataset.notes_path()).unwrap();
    let hand = hands
        .iter()
        .find(|n| n.piece_id.as_str() == second["piece"] && u64::from(n.note_id) == second["note"])
        .and_then(|n| n.hand)
        .expect("the simulated corpus names each note's hand");
    let other = if hand == data_schema::Hand::Left {
        "R2"
    } else {
        "L2"
    };
    let (status, answer) = request(
        &address,
        "POST",
        "/api/decide",
        &mine,
        &format!(r#"{{"index": 1, "verdict": "{other}"}}"#),
    );
    assert_eq!(status, 400, "{answer}");
    assert!(answer.contains("hand's (notes.parquet)"), "{answer}");
    // A second reviewer's app, started now, has the note ann decided first, with her word,
    // and ben's agreeing finger is recorded as agreement.
    let (mut ben, ben_address) = serve_as(&root, "ben");
    let ben_own = [("Host", ben_address.as_str())];
    let (_, ben_page) = request(&ben_address, "GET", "/", &ben_own, "");
    let ben_token = token_of(&ben_page);
    assert_ne!(ben_token, token, "each server its own token");
    let (_, ben_queue) = request(&ben_address, "GET", "/api/queue", &ben_own, "");
    let ben_queue: serde_json::Value = serde_json::from_str(&ben_queue).unwrap();
    assert_eq!(ben_queue["notes"][0]["note"], first["note"]);
    assert_eq!(
        ben_queue["notes"][0]["others"][0]["reviewer"], "ann",
        "{ben_queue}"
    );
    let ben_origin = format!("http://{ben_address}");
    let ben_mine = [
        ("Host", ben_address.as_str()),
        ("Origin", ben_origin.as_str()),
        ("X-Tipiano-Token", ben_token.as_str()),
    ];
    let (status, answer) = request(
        &ben_address,
        "POST",
        "/api/decide",
        &ben_mine,
        r#"{"index": 0, "verdict": "ok"}"#,
    );
    assert_eq!(status, 200, "{answer}");
    assert!(answer.contains("\"outcome\":\"agreed\""), "{answer}");
    for server in [&mut child, &mut ben] {
        server.kill().unwrap();
        server.wait().unwrap();
    }
    let status = tipiano(&[
        "annot",
        "status",
        "--dataset",
        root.to_str().unwrap(),
        "--json",
    ]);
    let status: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    assert_eq!(status["doubly_reviewed"], 1, "{status}");
    let rows = fingering::read(&dataset.fingering_path()).unwrap();
    let row = rows
        .iter()
        .find(|r| r.piece_id.as_str() == first["piece"] && u64::from(r.note_id) == first["note"])
        .unwrap();
    assert_eq!(row.source, Source::Human);
    assert_eq!(row.reviewer.as_deref(), Some("ann"));
    let log = std::fs::read_to_string(dataset.audit_path()).unwrap();
    assert!(
        log.contains("\"comment\":\"clear\"") && log.contains("\"file\":\"annot serve\""),
        "{log}"
    );
    // The queue's other notes are marked queued, as `annot queue` marks them.
    let queued = rows
        .iter()
        .filter(|r| r.review == ReviewState::Queued)
        .count();
    assert!(queued >= 18, "{queued}");
}

#[test]
fn a_review_in_a_browser_with_keys_only_survives_kills_and_is_recorded_exactly() {
    let (Some(browser), Some(node)) = (chromium(), node_with("playwright-core")) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = extracted(dir.path());
    let log_path = dir.path().join("review.json");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scene/js/review_app.mjs");
    let run = Command::new(node)
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_tipiano"))
        .arg(&root)
        .arg(browser)
        .arg(&log_path)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        stderr(&run)
    );
    let log: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&log_path).unwrap()).unwrap();
    // Measured, said, not asserted as timings.
    eprintln!(
        "review app: key to disk {} ms, key to the page's answer {} ms, the server's write {} ms, page open {} ms",
        log["key_to_disk_ms"], log["key_to_answer_ms"], log["server_write_ms"], log["opened_ms"]
    );
    // 20 decisions and skips, and `c` and Enter around the one comment (its words typed).
    assert_eq!(log["review_keypresses"], 22);
    assert!(log["keypresses"].as_u64().unwrap() <= 45, "{log}");

    // fingering.parquet holds exactly the decisions made: 5 changed and 10 accepted by ann,
    // the 3 unsure and 2 skipped notes still the extractor's and queued.
    let dataset = Dataset::open(&root).unwrap();
    let rows = fingering::read(&dataset.fingering_path()).unwrap();
    for note in log["notes"].as_array().unwrap() {
        let row = rows
            .iter()
            .find(|r| r.piece_id.as_str() == note["piece"] && u64::from(r.note_id) == note["note"])
            .unwrap();
        match note["outcome"].as_str() {
            Some("changed" | "accepted") => {
                assert_eq!(row.source, Source::Human, "{note}");
                assert_eq!(
                    data_schema::FingeringCode::get(row.code),
                    code(&note["verdict"]),
                    "{note}"
                );
                assert_eq!(row.review, ReviewState::Reviewed, "{note}");
            }
            _ => {
                assert!(row.source.is_automatic(), "{note}: {:?}", row.source);
                assert_eq!(row.review, ReviewState::Queued, "{note}");
                assert_eq!(
                    data_schema::FingeringCode::get(row.code),
                    code(&note["proposed"]),
                    "{note}"
                );
            }
        }
    }
    // audit.jsonl: every decision, the four undone and made again among them, each committed.
    let audit = std::fs::read_to_string(dataset.audit_path()).unwrap();
    let count = |outcome: &str| audit.matches(&format!("\"outcome\":\"{outcome}\"")).count();
    assert_eq!(
        [
            count("changed"),
            count("accepted"),
            count("unsure"),
            count("undone")
        ],
        [5, 11, 6, 4],
        "{audit}"
    );
    let comment = serde_json::to_string(&log["comment"]).unwrap();
    assert_eq!(
        audit.matches(&format!("\"comment\":{comment}")).count(),
        2,
        "the unsure note's comment, made again after the undo: {audit}"
    );
    let decisions = audit.matches("\"kind\":\"decision\"").count();
    assert_eq!(audit.matches("\"kind\":\"commit\"").count(), decisions);
    let status = tipiano(&[
        "annot",
        "status",
        "--dataset",
        root.to_str().unwrap(),
        "--json",
    ]);
    let status: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    assert_eq!(status["total"]["reviewed"]["r1"], 15);
    assert_eq!(status["total"]["unsure"]["r1"], 3);
}

/// `R3` as its code.
fn code(short: &serde_json::Value) -> u8 {
    let text = short.as_str().unwrap();
    let finger: u8 = text[1..].parse().unwrap();
    if text.starts_with('L') {
        finger
    } else {
        finger + 5
    }
}
