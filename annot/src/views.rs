//! `annot queue --view`: beside a review file's pictures, a viewer page per queued piece
//! (`tipiano view` of its captured motion, keys lit and fingers numbered by the proposals) and
//! `index.html`, a row per queued note in the review file's order linking to the page a second
//! before its onset (`<piece>.html#t=…`), so that a pianist can look at the hand in 3-D around
//! the note as well as at its picture.
//!
//! A page holds the whole piece: 2.1 MB of three.js plus about 340 bytes per frame of captured
//! motion (a 3-minute piece, 6 MB). Each piece's page is written once however many of its
//! notes are queued, and the index is small; the sizes are in [`ViewsSummary`].

use crate::queue::{Queue, picture_name};
use data_schema::DataError;
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::tables::fingering::Choice;
use std::collections::BTreeSet;
use std::path::Path;

/// How long before a note's onset its link opens the page, seconds: time to see the hand
/// arrive.
pub const LEAD_S: f64 = 1.0;

/// The index's file name among the pictures.
pub const INDEX: &str = "index.html";

/// What the pages came to.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ViewsSummary {
    /// Pages, one per queued piece.
    pub pages: usize,
    /// Their bytes in all.
    pub bytes: usize,
    /// The largest page's bytes.
    pub largest_bytes: usize,
}

/// Writes a page per queued piece and the index into `dir`.
pub fn write(dataset: &Dataset, queue: &Queue, dir: &Path) -> Result<ViewsSummary, DataError> {
    let pieces: BTreeSet<&PieceId> = queue.notes.iter().map(|q| &q.note.piece_id).collect();
    let mut summary = ViewsSummary {
        pages: 0,
        bytes: 0,
        largest_bytes: 0,
    };
    let pages = scene::view::Pages::read(dataset, Choice::Best)?;
    for piece in pieces {
        let out = dir.join(page_name(piece));
        let page = pages.write(piece, &[MotionSource::Captured], &[], &out)?;
        summary.pages += 1;
        summary.bytes += page.bytes;
        summary.largest_bytes = summary.largest_bytes.max(page.bytes);
    }
    let mut html = String::from(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Review queue</title>\n\
         <style>body{font:14px system-ui,sans-serif;margin:2em}td,th{padding:2px 10px;text-align:left}\
         tr:nth-child(even){background:#f2f2f2}</style></head><body>\n<h1>Review queue</h1>\n\
         <p>Each note opens its piece's page a second before the onset (space plays); the picture \
         is the review file's.</p>\n<table>\n<tr><th>rank</th><th>piece</th><th>note</th>\
         <th>onset s</th><th>key</th><th>proposed</th><th>confidence</th><th>3-D</th><th>picture</th></tr>\n",
    );
    for (rank, q) in queue.notes.iter().enumerate() {
        let n = &q.note;
        let at = (n.onset_s - LEAD_S).max(0.0);
        let page = page_name(&n.piece_id);
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{}</td><td>{}</td><td>{:.3}</td>\
             <td><a href=\"{page}#t={at:.2}\">view</a></td><td><a href=\"{}\">svg</a></td></tr>\n",
            rank + 1,
            n.piece_id,
            n.note_id,
            n.onset_s,
            n.key.name(),
            q.fingering
                .code
                .assignment()
                .map(|(hand, finger)| format!("{}{}", hand.letter(), finger.number()))
                .unwrap_or_default(),
            q.fingering.confidence,
            picture_name(q),
        ));
    }
    html.push_str("</table>\n</body></html>\n");
    data_schema::durable::atomic::write_bytes_atomic(&dir.join(INDEX), html.as_bytes())?;
    summary.bytes += html.len();
    Ok(summary)
}

/// A piece's page among the pictures. Piece ids are file-name safe (`PieceId`), and HTML-safe.
pub fn page_name(piece: &PieceId) -> String {
    format!("{piece}.html")
}
