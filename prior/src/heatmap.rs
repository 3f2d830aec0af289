//! The prior as a picture: key × finger, per hand, frames measured and spread.

use crate::Prior;
use data_schema::tables::prior::Basis;
use data_schema::{Finger, Hand, Key};
use std::fmt::Write;

const CELL_W: f32 = 9.0;
const CELL_H: f32 = 14.0;
const LEFT: f32 = 60.0;

/// Writes [`render`]'s SVG to `path` atomically.
pub fn write(prior: &Prior, path: &std::path::Path) -> Result<(), data_schema::DataError> {
    data_schema::atomic::write_bytes_atomic(path, render(prior).as_bytes())
}

/// An SVG with four panels (left n, left σ, right n, right σ); interpolated entries hatched
/// grey-blue, geometric ones grey.
pub fn render(prior: &Prior) -> String {
    let panel_h = 5.0 * CELL_H + 34.0;
    let width = LEFT + Key::COUNT as f32 * CELL_W + 20.0;
    let height = 4.0 * panel_h + 30.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="11">"#
    );
    let max_n = prior.entries.iter().map(|e| e.n).max().unwrap_or(1).max(1) as f32;
    let max_sd = prior
        .entries
        .iter()
        .filter(|e| e.basis == Basis::Measured)
        .map(|e| e.std().element_sum() / 3.0)
        .fold(1e-6f32, f32::max);
    let mut top = 20.0;
    for hand in Hand::BOTH {
        for (label, is_n) in [("frames n (log scale)", true), ("σ, mean of x/y/z", false)] {
            let _ = writeln!(
                svg,
                r#"<text x="4" y="{:.0}">{} hand: {label}</text>"#,
                top + 12.0,
                hand
            );
            for (row, finger) in Finger::ALL.iter().enumerate() {
                let y = top + 18.0 + row as f32 * CELL_H;
                let _ = writeln!(
                    svg,
                    r#"<text x="4" y="{:.0}">{}</text>"#,
                    y + 11.0,
                    finger.name()
                );
                for key in Key::all() {
                    let e = prior.entry(hand, *finger, key);
                    let x = LEFT + key.index() as f32 * CELL_W;
                    let fill = match (e.basis, is_n) {
                        (Basis::Geometric, _) => "#bbbbbb".to_string(),
                        (Basis::Interpolated, _) => "#9db4c8".to_string(),
                        (Basis::Measured, true) => {
                            shade(((e.n as f32).ln() / max_n.ln()).clamp(0.0, 1.0))
                        }
                        (Basis::Measured, false) => {
                            shade(1.0 - (e.std().element_sum() / 3.0 / max_sd).clamp(0.0, 1.0))
                        }
                    };
                    let _ = writeln!(
                        svg,
                        r#"<rect x="{x:.1}" y="{y:.1}" width="{CELL_W}" height="{CELL_H}" fill="{fill}"><title>{} {} {}: n {}, σ {:.1}/{:.1}/{:.1} mm, {}</title></rect>"#,
                        hand,
                        finger.name(),
                        key.name(),
                        e.n,
                        e.std().x * 1000.0,
                        e.std().y * 1000.0,
                        e.std().z * 1000.0,
                        e.basis.as_str()
                    );
                }
            }
            top += panel_h;
        }
    }
    let _ = writeln!(
        svg,
        r#"<text x="4" y="{:.0}">dark: many frames / small σ · blue-grey: interpolated · grey: geometric (no data)</text>"#,
        height - 8.0
    );
    svg.push_str("</svg>\n");
    svg
}

/// White (0) to dark green (1).
fn shade(t: f32) -> String {
    let c = |from: f32, to: f32| (from + (to - from) * t).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        c(247.0, 0.0),
        c(252.0, 90.0),
        c(245.0, 50.0)
    )
}
