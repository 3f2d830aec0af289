//! The picture beside each queued note: the keys around it seen from above, each named, with
//! every fingertip of both hands at the onset frame, the proposed finger ringed green and the
//! runner-up orange. Plain SVG, so it opens in any browser next to the spreadsheet.

use crate::review_file::short;
use data_schema::keyboard::Keyboard;
use data_schema::tables::fingering::NoteFingering;
use data_schema::tables::motion::Motion;
use data_schema::tables::notes::Note;
use data_schema::{Finger, FingeringCode, Hand, Joint};
use std::fmt::Write;

/// Pixels per metre (4 px per mm).
const SCALE: f32 = 4000.0;
/// Keys shown either side of the note, metres along the keyboard.
const HALF_SPAN: f32 = 0.13;

/// The SVG for `note`, proposed as `fingering` says, at `frame` of `motion`.
pub fn render(
    keyboard: &Keyboard,
    motion: &Motion,
    frame: usize,
    note: &Note,
    fingering: &NoteFingering,
) -> String {
    let centre = keyboard.key(note.key).centre_y();
    let (y0, y1) = (centre - HALF_SPAN, centre + HALF_SPAN);
    let (x0, x1) = (-0.02f32, 0.19f32);
    let width = (y1 - y0) * SCALE;
    let height = (x1 - x0) * SCALE + 40.0;
    // Keyboard Y runs left to right; X (towards the pianist) runs down the picture.
    let px = |y: f32, x: f32| ((y - y0) * SCALE, (x - x0) * SCALE + 30.0);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="12">"#
    );
    let title = format!(
        "{} note {} · {} at {:.3} s · proposed {} ({:.0} %), runner-up {}",
        note.piece_id,
        note.note_id,
        note.key.name(),
        note.onset_s,
        short(fingering.code),
        100.0 * fingering.confidence,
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
                "#9fc5e8"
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
                Some("#2e7d32")
            } else if Some(code) == fingering.runner_up {
                Some("#ef6c00")
            } else {
                None
            };
            if let Some(colour) = ring {
                let _ = writeln!(
                    svg,
                    r#"<circle cx="{a:.1}" cy="{b:.1}" r="14" fill="none" stroke="{colour}" stroke-width="3"/>"#
                );
            }
            let colour = if hand == Hand::Left {
                "#c62828"
            } else {
                "#1565c0"
            };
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
    svg.push_str("</svg>\n");
    svg
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
