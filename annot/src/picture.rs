//! The picture beside each queued note: the keys around it seen from above, each named, with
//! every fingertip of both hands at the onset frame, the proposed finger ringed green and the
//! runner-up orange (the view widened until both are in it), the notes sounding within a second
//! marked on their keys with their fingers, and a legend. Plain SVG, so it opens in any browser
//! next to the spreadsheet.

use crate::queue::QueuedNote;
use crate::review_file::{confidence, short};
use data_schema::keyboard::Keyboard;
use data_schema::tables::motion::Motion;
use data_schema::{Finger, FingeringCode, Hand, Joint};
use std::fmt::Write;

/// Pixels per metre (4 px per mm).
const SCALE: f32 = 4000.0;
/// Keys shown either side of the note at least, metres along the keyboard.
const HALF_SPAN: f32 = 0.13;
/// Room kept beyond a ringed fingertip at the picture's edge, metres.
const RING_ROOM: f32 = 0.03;
/// The legend's height, pixels.
const LEGEND_PX: f32 = 78.0;

const PROPOSED: &str = "#2e7d32";
const RUNNER_UP: &str = "#ef6c00";
const LEFT: &str = "#c62828";
const RIGHT: &str = "#1565c0";
const SOUNDING: &str = "#9fc5e8";
const AROUND: &str = "#6a1b9a";
/// The width kept for a neighbouring note's label, pixels, and the rows of them above the keys.
const AROUND_LABEL_PX: f32 = 64.0;
const AROUND_ROWS: usize = 4;

/// The SVG for the queued note `q` at `frame` of `motion`.
pub fn render(keyboard: &Keyboard, motion: &Motion, frame: usize, q: &QueuedNote) -> String {
    let (note, fingering) = (&q.note, &q.fingering);
    let tip_of = |code: FingeringCode| {
        let (hand, finger) = code.assignment()?;
        motion.position(hand, frame, Joint::tip(finger))
    };
    let centre = keyboard.key(note.key).centre_y();
    let (mut y0, mut y1) = (centre - HALF_SPAN, centre + HALF_SPAN);
    // Widened to hold the proposed and the runner-up fingertips, wherever they are.
    for tip in [Some(fingering.code), fingering.runner_up]
        .into_iter()
        .flatten()
        .filter_map(tip_of)
    {
        y0 = y0.min(tip.y - RING_ROOM);
        y1 = y1.max(tip.y + RING_ROOM);
    }
    let (x0, x1) = (-0.02f32, 0.19f32);
    let width = (y1 - y0) * SCALE;
    let keys_bottom = (x1 - x0) * SCALE + 40.0;
    let height = keys_bottom + LEGEND_PX;
    // Keyboard Y runs left to right; X (towards the pianist) runs down the picture.
    let px = |y: f32, x: f32| ((y - y0) * SCALE, (x - x0) * SCALE + 30.0);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="12">"#
    );
    let title = format!(
        "{} note {} · {} at {:.3} s · proposed {} (confidence {}), runner-up {}",
        note.piece_id,
        note.note_id,
        note.key.name(),
        note.onset_s,
        short(fingering.code),
        confidence(fingering.confidence),
        fingering.runner_up.map(short).unwrap_or_else(|| "–".into())
    );
    let _ = writeln!(svg, r#"<text x="6" y="18">{}</text>"#, escape(&title));
    // White keys first, black keys over them; the note's key filled.
    for black in [false, true] {
        for shape in keyboard.keys() {
            if shape.key.is_black() != black {
                continue;
            }
            let (min, max) = shape.outline.bounds();
            if max.y < y0 || min.y > y1 {
                continue;
            }
            let points: Vec<String> = shape
                .outline
                .points()
                .iter()
                .map(|p| {
                    let (a, b) = px(p.y, p.x);
                    format!("{a:.1},{b:.1}")
                })
                .collect();
            let fill = if shape.key == note.key {
                SOUNDING
            } else if black {
                "#333"
            } else {
                "#fff"
            };
            let _ = writeln!(
                svg,
                r##"<polygon points="{}" fill="{fill}" stroke="#888" stroke-width="1"/>"##,
                points.join(" ")
            );
        }
    }
    // Every key shown named at its front end, the sounding one in bold: a reviewer reads the
    // neighbourhood without counting keys from the title.
    for shape in keyboard.keys() {
        let (min, max) = shape.outline.bounds();
        let middle = (min.y + max.y) / 2.0;
        if middle < y0 || middle > y1 {
            continue;
        }
        let black = shape.key.is_black();
        let (a, b) = px(middle, max.x - if black { 0.006 } else { 0.008 });
        let (weight, colour) = if shape.key == note.key {
            ("bold", "#000")
        } else if black {
            ("normal", "#fff")
        } else {
            ("normal", "#333")
        };
        let _ = writeln!(
            svg,
            r##"<text x="{a:.1}" y="{b:.1}" text-anchor="middle" font-size="{}" font-weight="{weight}" fill="{colour}">{}</text>"##,
            if black { 8 } else { 10 },
            shape.key.name()
        );
    }
    // The notes sounding near it, in the strip above the keys: finger and time from this
    // onset over a tick on the key's back end, each label in the first row where it overlaps
    // none placed before (nearest in time first).
    let mut rows: Vec<Vec<(f32, f32)>> = Vec::new();
    for (other, code) in &q.around {
        let centre = keyboard.key(other.key).centre_y();
        if centre < y0 || centre > y1 {
            continue;
        }
        let (a, top) = px(centre, x0.max(0.0));
        let span = (a - AROUND_LABEL_PX / 2.0, a + AROUND_LABEL_PX / 2.0);
        let free = |row: &Vec<(f32, f32)>| row.iter().all(|&(l, r)| span.1 < l || span.0 > r);
        let row = match rows.iter().position(free) {
            Some(row) => row,
            None if rows.len() < AROUND_ROWS => {
                rows.push(Vec::new());
                rows.len() - 1
            }
            None => continue,
        };
        rows[row].push(span);
        let b = top - 6.0 - 14.0 * row as f32;
        let _ = writeln!(
            svg,
            r#"<line x1="{a:.1}" y1="{:.1}" x2="{a:.1}" y2="{:.1}" stroke="{AROUND}" stroke-width="1"/><text x="{a:.1}" y="{b:.1}" text-anchor="middle" font-size="10" fill="{AROUND}">{} {:+.2} s</text>"#,
            b + 2.0,
            top + 6.0,
            short(*code),
            other.onset_s - note.onset_s
        );
    }
    for hand in Hand::BOTH {
        for finger in Finger::ALL {
            let Some(tip) = motion.position(hand, frame, Joint::tip(finger)) else {
                continue;
            };
            if tip.y < y0 || tip.y > y1 {
                continue;
            }
            let code = FingeringCode::of(hand, finger);
            let (a, b) = px(tip.y, tip.x.clamp(x0, x1));
            let ring = if code == fingering.code {
                Some(PROPOSED)
            } else if Some(code) == fingering.runner_up {
                Some(RUNNER_UP)
            } else {
                None
            };
            if let Some(colour) = ring {
                let _ = writeln!(
                    svg,
                    r#"<circle cx="{a:.1}" cy="{b:.1}" r="14" fill="none" stroke="{colour}" stroke-width="3"/>"#
                );
            }
            let colour = if hand == Hand::Left { LEFT } else { RIGHT };
            let _ = writeln!(
                svg,
                r#"<circle cx="{a:.1}" cy="{b:.1}" r="8" fill="{colour}" opacity="0.85"/><text x="{:.1}" y="{:.1}" fill="{colour}">{} {:+.0} mm</text>"#,
                a + 16.0,
                b + 4.0,
                short(code),
                tip.z * 1000.0
            );
        }
    }
    legend(&mut svg, keys_bottom, q, |code| tip_of(code).is_some());
    svg.push_str("</svg>\n");
    svg
}

/// What the picture's marks mean, below the keys; a ringed finger whose fingertip the capture
/// lacks at this frame is said to be missing rather than silently not drawn.
fn legend(svg: &mut String, top: f32, q: &QueuedNote, captured: impl Fn(FingeringCode) -> bool) {
    let ring = |svg: &mut String, x: f32, y: f32, colour: &str| {
        let _ = writeln!(
            svg,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="6" fill="none" stroke="{colour}" stroke-width="2.5"/>"#
        );
    };
    let dot = |svg: &mut String, x: f32, y: f32, colour: &str| {
        let _ = writeln!(
            svg,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="{colour}" opacity="0.85"/>"#
        );
    };
    let text = |svg: &mut String, x: f32, y: f32, words: &str| {
        let _ = writeln!(
            svg,
            r#"<text x="{x:.1}" y="{:.1}">{}</text>"#,
            y + 4.0,
            escape(words)
        );
    };
    let said = |code: FingeringCode, what: &str| {
        if captured(code) {
            format!("{what} {}", short(code))
        } else {
            format!("{what} {}: not captured at this frame", short(code))
        }
    };
    let (y, x) = (top + 14.0, 12.0);
    ring(svg, x, y, PROPOSED);
    text(svg, x + 12.0, y, &said(q.fingering.code, "proposed"));
    match q.fingering.runner_up {
        Some(code) => {
            ring(svg, x + 230.0, y, RUNNER_UP);
            text(svg, x + 242.0, y, &said(code, "runner-up"));
        }
        None => text(svg, x + 230.0, y, "no runner-up"),
    }
    let y = y + 20.0;
    dot(svg, x, y, LEFT);
    text(svg, x + 12.0, y, "left hand");
    dot(svg, x + 100.0, y, RIGHT);
    text(svg, x + 112.0, y, "right hand");
    let _ = writeln!(
        svg,
        r##"<rect x="{:.1}" y="{:.1}" width="14" height="10" fill="{SOUNDING}" stroke="#888"/>"##,
        x + 200.0,
        y - 5.0
    );
    text(svg, x + 220.0, y, "the note's key");
    let y = y + 20.0;
    text(
        svg,
        x - 6.0,
        y,
        "R3 -4 mm: a fingertip 4 mm below the white key tops (pressing), +: above them",
    );
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" fill="{AROUND}">L2 -0.21 s (above a key): a note within 1 s, its finger and time from this one</text>"#,
        x - 6.0,
        y + 20.0
    );
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
