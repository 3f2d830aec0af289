//! Where review stands: per piece and in total, and how far reviewers agree.

use crate::audit::{self, Decision, Outcome, Verdict};
use data_schema::PieceId;
use data_schema::dataset::Dataset;
use data_schema::durable::lock::ReadLock;
use data_schema::tables::fingering::{self, NoteFingering, ReviewPass, ReviewState};
use data_schema::{DataError, FingeringCode, Missing};
use std::collections::{BTreeMap, HashMap, HashSet};

/// Notes with a committed decision, per review pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PerPass {
    /// First pass.
    pub r1: usize,
    /// Second pass.
    pub r2: usize,
    /// Third pass.
    pub r3: usize,
}

impl PerPass {
    /// The count of `pass`.
    pub fn get(&self, pass: ReviewPass) -> usize {
        match pass {
            ReviewPass::R1 => self.r1,
            ReviewPass::R2 => self.r2,
            ReviewPass::R3 => self.r3,
        }
    }

    /// All passes together.
    pub fn total(&self) -> usize {
        self.r1 + self.r2 + self.r3
    }

    fn get_mut(&mut self, pass: ReviewPass) -> &mut usize {
        match pass {
            ReviewPass::R1 => &mut self.r1,
            ReviewPass::R2 => &mut self.r2,
            ReviewPass::R3 => &mut self.r3,
        }
    }
}

/// Counts for one piece (or the total).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Counts {
    /// Notes with a fingering row.
    pub notes: usize,
    /// Automatic proposals (rule, model) never queued: accepted as they are.
    pub automatic: usize,
    /// Waiting in a queue.
    pub queued: usize,
    /// Notes with a committed finger, per pass.
    pub reviewed: PerPass,
    /// Notes whose reviewers said only "unsure" (`?`) in a pass, per pass: still queued.
    pub unsure: PerPass,
    /// Notes whose reviewers disagree.
    pub conflicts: usize,
}

/// A note two reviewers of one pass decided differently.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Conflict {
    /// The note.
    pub piece_id: PieceId,
    /// See `piece_id`.
    pub note_id: u32,
    /// The pass.
    pub pass: ReviewPass,
    /// Each reviewer's finger (code), in the order they applied.
    pub decisions: Vec<(String, FingeringCode)>,
}

/// A reviewer's comment on a note, with what they decided.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Comment {
    /// The note.
    pub piece_id: PieceId,
    /// See `piece_id`.
    pub note_id: u32,
    /// The pass.
    pub pass: ReviewPass,
    /// Who wrote it.
    pub reviewer: String,
    /// What their decision did.
    pub outcome: Outcome,
    /// Their finger (for an unsure decision, the code as it stayed).
    pub code: FingeringCode,
    /// The comment.
    pub comment: String,
}

/// The whole picture.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Status {
    /// Per piece.
    pub pieces: BTreeMap<String, Counts>,
    /// All pieces.
    pub total: Counts,
    /// Every conflict not yet settled (a decision in a later pass settles one).
    pub conflicts: Vec<Conflict>,
    /// Notes decided by two reviewers in one pass.
    pub doubly_reviewed: usize,
    /// Cohen's kappa over those (first two reviewers of each note), when there are any.
    pub kappa: Option<f64>,
    /// Every reviewer's latest comment on a note in a pass, by piece, note and pass; the unsure ones
    /// ([`Outcome::Unsure`]) are the notes a reviewer could not tell.
    pub comments: Vec<Comment>,
}

/// The status of `dataset`'s review, read as it stands ([`audit::committed`]: a batch a
/// killed `apply` left is judged, nothing is written), then counted.
pub fn of_dataset(dataset: &Dataset, lock: &ReadLock) -> Result<Status, DataError> {
    let decisions = audit::committed(dataset, lock)?.decisions;
    let path = dataset.fingering_path();
    if !path.exists() {
        return Err(DataError::missing(
            &path,
            Missing::Fingering,
            "no fingering yet: nothing has been extracted",
        ));
    }
    Ok(status(&fingering::read(&path)?, &decisions))
}

/// The status of `rows` given the committed `decisions`.
pub fn status(rows: &[NoteFingering], decisions: &[Decision]) -> Status {
    let mut pieces: BTreeMap<String, Counts> = BTreeMap::new();
    let open: HashSet<(&PieceId, u32)> = rows
        .iter()
        .filter(|r| r.review == ReviewState::Conflict)
        .map(|r| (&r.piece_id, r.note_id))
        .collect();
    for r in rows {
        let c = pieces.entry(r.piece_id.to_string()).or_default();
        c.notes += 1;
        match r.review {
            ReviewState::Queued => c.queued += 1,
            ReviewState::Conflict => c.conflicts += 1,
            ReviewState::Unreviewed if r.source.is_automatic() => c.automatic += 1,
            _ => {}
        }
    }
    // Per (note, pass): each reviewer's standing word.
    let by_note = audit::standing(decisions);
    let mut conflicts = Vec::new();
    let mut pairs = Vec::new();
    let mut comments = Vec::new();
    for ((piece, note, pass), list) in &by_note {
        let fingers: Vec<(String, FingeringCode)> = list
            .iter()
            .filter_map(|d| match d.verdict() {
                Some(Verdict::Finger(code)) => Some((d.reviewer.clone(), code)),
                _ => None,
            })
            .collect();
        let counts = pieces.entry(piece.to_string()).or_default();
        if fingers.is_empty() {
            *counts.unsure.get_mut(*pass) += 1;
        } else {
            *counts.reviewed.get_mut(*pass) += 1;
        }
        if fingers.len() >= 2 {
            pairs.push((fingers[0].1.get(), fingers[1].1.get()));
            if fingers.iter().any(|d| d.1 != fingers[0].1) && open.contains(&(piece, *note)) {
                conflicts.push(Conflict {
                    piece_id: piece.clone(),
                    note_id: *note,
                    pass: *pass,
                    decisions: fingers.clone(),
                });
            }
        }
        comments.extend(list.iter().filter_map(|d| {
            Some(Comment {
                piece_id: piece.clone(),
                note_id: *note,
                pass: *pass,
                reviewer: d.reviewer.clone(),
                outcome: d.outcome,
                code: d.new_code,
                comment: d.comment.clone()?,
            })
        }));
    }
    let mut total = Counts::default();
    for c in pieces.values() {
        total.notes += c.notes;
        total.automatic += c.automatic;
        total.queued += c.queued;
        total.conflicts += c.conflicts;
        for &pass in ReviewPass::ALL {
            *total.reviewed.get_mut(pass) += c.reviewed.get(pass);
            *total.unsure.get_mut(pass) += c.unsure.get(pass);
        }
    }
    Status {
        pieces,
        total,
        conflicts,
        doubly_reviewed: pairs.len(),
        kappa: cohen_kappa(&pairs),
        comments,
    }
}

/// `s` as a page (`annot serve`'s status): per piece and pass, kappa, conflicts, and every
/// comment, the unsure notes first.
pub fn html(s: &Status) -> String {
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('"', "&quot;")
    };
    let mut out = String::from(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Review status</title>\
         <style>body{font:14px system-ui,sans-serif;margin:2em}td,th{padding:2px 10px;text-align:right}\
         td:first-child,th:first-child,.text td{text-align:left}tr:nth-child(even){background:#f2f2f2}</style>\
         </head><body><h1>Review status</h1><p><a href=\"/\">back to the queue</a></p><table><tr><th>piece</th>\
         <th>notes</th><th>automatic</th><th>queued</th><th>R1</th><th>R2</th><th>R3</th>\
         <th>unsure</th><th>conflicts</th></tr>",
    );
    let row = |out: &mut String, name: &str, c: &Counts| {
        out.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(name),
            c.notes,
            c.automatic,
            c.queued,
            c.reviewed.r1,
            c.reviewed.r2,
            c.reviewed.r3,
            c.unsure.total(),
            c.conflicts
        ))
    };
    for (piece, c) in &s.pieces {
        row(&mut out, piece, c);
    }
    row(&mut out, "total", &s.total);
    out.push_str("</table>");
    out.push_str(&match s.kappa {
        Some(k) => format!(
            "<p>Cohen's kappa over {} doubly reviewed notes: {k:.3}</p>",
            s.doubly_reviewed
        ),
        None => "<p>No doubly reviewed notes: kappa undefined.</p>".into(),
    });
    out.push_str(&format!("<h2>Conflicts ({})</h2><ul>", s.conflicts.len()));
    for c in &s.conflicts {
        let who: Vec<String> = c
            .decisions
            .iter()
            .map(|(r, code)| format!("{}: {}", esc(r), crate::review_file::short(*code)))
            .collect();
        out.push_str(&format!(
            "<li>{} note {} ({}): {}</li>",
            esc(c.piece_id.as_str()),
            c.note_id,
            c.pass.as_str(),
            who.join(", ")
        ));
    }
    out.push_str("</ul>");
    let mut comments: Vec<&Comment> = s.comments.iter().collect();
    comments.sort_by_key(|c| c.outcome != Outcome::Unsure);
    out.push_str(&format!(
        "<h2>Comments ({}; unsure first)</h2><table class=\"text\"><tr><th>piece</th><th>note</th>\
         <th>pass</th><th>reviewer</th><th>said</th><th>comment</th></tr>",
        comments.len()
    ));
    for c in comments {
        let said = match c.outcome {
            Outcome::Unsure => "unsure".to_string(),
            _ => crate::review_file::short(c.code),
        };
        out.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{said}</td><td>{}</td></tr>",
            esc(c.piece_id.as_str()),
            c.note_id,
            c.pass.as_str(),
            esc(&c.reviewer),
            esc(&c.comment)
        ));
    }
    out.push_str("</table></body></html>\n");
    out
}

/// Cohen's kappa of two raters over `pairs` of categories; `None` without pairs or when
/// chance agreement is total (both raters always said the same one category).
pub fn cohen_kappa(pairs: &[(u8, u8)]) -> Option<f64> {
    if pairs.is_empty() {
        return None;
    }
    let n = pairs.len() as f64;
    let observed = pairs.iter().filter(|(a, b)| a == b).count() as f64 / n;
    let mut first: HashMap<u8, f64> = HashMap::new();
    let mut second: HashMap<u8, f64> = HashMap::new();
    for &(a, b) in pairs {
        *first.entry(a).or_default() += 1.0 / n;
        *second.entry(b).or_default() += 1.0 / n;
    }
    let chance: f64 = first
        .iter()
        .map(|(c, p)| p * second.get(c).copied().unwrap_or(0.0))
        .sum();
    (chance < 1.0).then(|| (observed - chance) / (1.0 - chance))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kappa_matches_a_worked_example() {
        // 10 notes: 7 agreements; rater A says 7 five times, 8 five times; rater B says 7 six
        // times, 8 four times. Pairs: (7,7)x4, (8,8)x3, (7,8)x1, (8,7)x2.
        // p_o = 0.7, p_e = 0.5*0.6 + 0.5*0.4 = 0.5, kappa = 0.2 / 0.5 = 0.4.
        let mut pairs = vec![(7, 7); 4];
        pairs.extend([(8, 8); 3]);
        pairs.push((7, 8));
        pairs.extend([(8, 7); 2]);
        assert!((cohen_kappa(&pairs).unwrap() - 0.4).abs() < 1e-12);
        assert_eq!(cohen_kappa(&[]), None);
        assert_eq!(cohen_kappa(&[(7, 7), (7, 7)]), None);
    }
}
