//! `tipiano view` in a real browser: headless Chromium (software WebGL, flags pinned below)
//! opens the page at a time given in its link, the page's state says it holds 88 keys and 42
//! joints per motion and lights exactly the keys that sound then, and its screenshot matches the
//! committed reference by a named measure. `annot queue --view` links every queued note to its
//! moment in its piece's page.

use crate::common::{chromium, mozart_corpus, stderr, tipiano};
use data_schema::dataset::Dataset;
use data_schema::tables::notes;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

/// How the browser runs: headless, software rendering (SwiftShader through ANGLE), a fixed
/// window at a device scale of 1, and enough virtual time for the page to load and draw.
const FLAGS: [&str; 9] = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
    "--window-size=960,600",
    "--virtual-time-budget=8000",
];

/// The screenshot's measure: the mean absolute difference, in grey levels of 255, between the
/// two images shrunk to [`GRID`] cells of mean grey (Rec. 601 luma).
const GRID: (usize, usize) = (96, 60);
/// Most difference a screenshot may have from the reference: 0.000 measured on the machine that
/// made it (SwiftShader draws the same pixels each run), while the same page 7 s later, hands
/// and lit keys elsewhere, is 1.49 away: a third of that leaves room for another machine's text
/// antialiasing and still refuses a wrong frame.
const MOST_DIFFERENCE: f64 = 0.5;

fn fixture(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(path)
}

fn page_url(page: &Path, at_s: f64) -> String {
    format!("file://{}#t={at_s}", page.display())
}

/// The page's `#tipiano-state` after it has loaded at `at_s`.
fn state(browser: &str, page: &Path, at_s: f64) -> serde_json::Value {
    state_at(browser, &page_url(page, at_s))
}

/// The page's `#tipiano-state` after `url` has loaded.
fn state_at(browser: &str, url: &str) -> serde_json::Value {
    let out = Command::new(browser)
        .args(FLAGS)
        .arg("--dump-dom")
        .arg(url)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let dom = String::from_utf8_lossy(&out.stdout);
    let start = dom.find("id=\"tipiano-state\"").expect("the state element");
    let text = &dom[start..];
    let json = &text[text.find('>').unwrap() + 1..text.find("</pre>").unwrap()];
    serde_json::from_str(&json.replace("&quot;", "\"")).unwrap_or_else(|e| panic!("{e}: {json}"))
}

/// A screenshot of the page at `at_s`, as [`GRID`] cells of mean grey.
fn screenshot(browser: &str, page: &Path, at_s: f64, png: &Path) -> Vec<f64> {
    let out = Command::new(browser)
        .args(FLAGS)
        .arg(format!("--screenshot={}", png.display()))
        .arg(page_url(page, at_s))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    grey_grid(png)
}

fn grey_grid(png_path: &Path) -> Vec<f64> {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    let channels = info.color_type.samples();
    let (w, h) = (info.width as usize, info.height as usize);
    let (gw, gh) = GRID;
    let mut cells = vec![(0.0, 0usize); gw * gh];
    for y in 0..h {
        for x in 0..w {
            let p = &pixels[(y * w + x) * channels..];
            let grey = 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]);
            let cell = &mut cells[(y * gh / h) * gw + x * gw / w];
            cell.0 += grey;
            cell.1 += 1;
        }
    }
    cells.into_iter().map(|(sum, n)| sum / n as f64).collect()
}

fn difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.len() as f64
}

#[test]
fn the_page_plays_the_piece_in_a_real_browser() {
    let dir = tempfile::tempdir().unwrap();
    let root = mozart_corpus(dir.path());
    let r = root.to_str().unwrap();
    let page = dir.path().join("page.html");
    let p = page.to_str().unwrap();
    let piece = "mozart_k265_var1_hands";
    let mut view = vec![
        "view",
        "--dataset",
        r,
        "--piece",
        piece,
        "--out",
        p,
        "--json",
    ];
    view.extend(["--motion", "captured", "--motion", "truth"]);
    let out = tipiano(&view);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["notes"], 219);
    // No network at view time: nothing in the page points outside it.
    let html = std::fs::read_to_string(&page).unwrap();
    for remote in ["http://", "https://", "src=\"//"] {
        let at = html.find(remote);
        assert!(
            at.is_none(),
            "{remote} at {:?}",
            at.map(|i| &html[i..i + 60])
        );
    }
    let Some(browser) = chromium() else { return };

    // Opened at a time inside the piece's longest note: every key sounding then is lit, no other.
    let dataset = Dataset::open(&root).unwrap();
    let all = notes::read(&dataset.notes_path()).unwrap();
    let long = all
        .iter()
        .max_by(|a, b| (a.offset_s - a.onset_s).total_cmp(&(b.offset_s - b.onset_s)))
        .unwrap();
    let at_s = ((long.onset_s + long.offset_s) / 2.0 * 100.0).round() / 100.0;
    let shown = state(&browser, &page, at_s);
    assert_eq!(shown["ready"], true, "{shown}");
    assert_eq!(shown["keys"], 2 * 88);
    assert_eq!(shown["joints"], serde_json::json!([42, 42]));
    let fps = dataset.info().fps;
    let frame_s = f64::from(fps.den) / f64::from(fps.num);
    let frame = (at_s / frame_s).round();
    assert_eq!(shown["frame"], frame as u64);
    let t = frame * frame_s;
    let expected: BTreeSet<String> = all
        .iter()
        .filter(|n| n.onset_s <= t && t < n.offset_s)
        .map(|n| n.key.name())
        .collect();
    assert!(expected.contains(&long.key.name()));
    let lit: BTreeSet<String> = shown["lit"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(lit, expected, "at {t} s");
    assert!(
        shown["fingers"].as_u64().unwrap() >= 1,
        "a finger number over a pressing tip: {shown}"
    );

    // Overlaid, the two motions share one keyboard.
    let overlaid = state_at(
        &browser,
        &format!("{}&layout=overlay", page_url(&page, at_s)),
    );
    assert_eq!(overlaid["layout"], "overlay", "{overlaid}");
    assert_eq!(overlaid["keys"], 88);
    assert_eq!(overlaid["lit"], shown["lit"]);

    // The picture at 5 s against the committed reference; the measure sees the hands move.
    let shot = screenshot(&browser, &page, 5.0, &dir.path().join("t5.png"));
    if let Some(keep) = std::env::var_os("TIPIANO_KEEP_VIEWER_SHOT") {
        std::fs::copy(dir.path().join("t5.png"), keep).unwrap();
    }
    let reference = grey_grid(&fixture("viewer/mozart_k265_var1_hands_t5.png"));
    let from_reference = difference(&shot, &reference);
    assert!(
        from_reference <= MOST_DIFFERENCE,
        "{from_reference:.2} grey levels from the reference"
    );
    let later = screenshot(&browser, &page, 12.0, &dir.path().join("t12.png"));
    let moved = difference(&later, &reference);
    eprintln!(
        "screenshot at 5 s: {from_reference:.3} grey levels from the reference; at 12 s: {moved:.3}"
    );
    assert!(
        moved > MOST_DIFFERENCE,
        "12 s is only {moved:.2} from the 5 s reference"
    );
}

#[test]
fn a_review_queue_links_each_note_to_its_moment_in_the_piece_s_page() {
    let dir = tempfile::tempdir().unwrap();
    let root = mozart_corpus(dir.path());
    let r = root.to_str().unwrap();
    let queue = dir.path().join("r1.csv");
    let q = queue.to_str().unwrap();
    for args in [
        vec!["annot", "extract", "--dataset", r],
        vec![
            "annot",
            "queue",
            "--dataset",
            r,
            "--out",
            q,
            "--max",
            "10",
            "--view",
        ],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    let pictures = dir.path().join("r1_pictures");
    let index = std::fs::read_to_string(pictures.join("index.html")).unwrap();
    // One link a queued note, in the review file's order, a second before its onset.
    let mut reader = csv::Reader::from_path(&queue).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 10);
    let links: Vec<&str> = index
        .split("<a href=\"")
        .skip(1)
        .filter(|l| l.contains(".html#t="))
        .collect();
    assert_eq!(links.len(), rows.len());
    for (row, link) in rows.iter().zip(&links) {
        let onset: f64 = row[3].parse().unwrap();
        let expected = format!("{}.html#t={:.2}", &row[1], (onset - 1.0).max(0.0));
        assert!(link.starts_with(&expected), "{link} for {expected}");
        assert!(pictures.join(format!("{}.html", &row[1])).exists());
    }
    // The review file is what it always was: `annot apply --check` reads it.
    let check = tipiano(&[
        "annot",
        "apply",
        q,
        "--dataset",
        r,
        "--reviewer",
        "ana",
        "--check",
    ]);
    assert!(check.status.success(), "{}", stderr(&check));

    let Some(browser) = chromium() else { return };
    let link = links[0].split('"').next().unwrap();
    let (page, at) = link.split_once("#t=").unwrap();
    let at: f64 = at.parse().unwrap();
    let shown = state(&browser, &pictures.join(page), at);
    let fps = Dataset::open(&root).unwrap().info().fps;
    let frame_s = f64::from(fps.den) / f64::from(fps.num);
    assert_eq!(shown["frame"], (at / frame_s).round() as u64, "{shown}");
    assert_eq!(shown["joints"], serde_json::json!([42]));
}
