//! The prior as a picture: key × finger, per hand, frames measured and spread.

use crate::Prior;
use data_schema::tables::prior::Basis;
use data_schema::{Finger, Hand, Key};
use std::fmt::Write;

const CELL_W: f32 = 9.0;
const CELL_H: f32 = 14.0;
const LEFT: f32 = 60.0;
/// Height of a panel: title, five finger rows, the key names, the colour legend.
const PANEL_H: f32 = 18.0 + 5.0 * CELL_H + 16.0 + 30.0;

/// The σ scale, mm: logarithmic from the capture's own spread to a hand's span, so that the
/// entries people compare (5 mm against 20 mm) get colours far apart; beyond it, the end colours.
const SIGMA_MM: (f32, f32) = (2.0, 40.0);
const SIGMA_TICKS_MM: [f32; 5] = [2.0, 5.0, 10.0, 20.0, 40.0];

/// Writes [`render`]'s SVG to `path` atomically.
pub fn write(prior: &Prior, path: &std::path::Path) -> Result<(), data_schema::DataError> {
    data_schema::durable::atomic::write_bytes_atomic(path, render(prior).as_bytes())
}

/// The position of `value` on a logarithmic scale from `low` to `high`, 0..=1.
fn on_log_scale(value: f32, (low, high): (f32, f32)) -> f32 {
    ((value.max(low) / low).ln() / (high / low).ln()).clamp(0.0, 1.0)
}

/// An SVG with four panels (left n, left σ, right n, right σ), each with the pitch of every C
/// along the keyboard and a colour legend in its unit; interpolated entries blue-grey,
/// geometric ones grey. Hovering a cell gives its numbers.
pub fn render(prior: &Prior) -> String {
    let width = LEFT + Key::COUNT as f32 * CELL_W + 20.0;
    let height = 4.0 * PANEL_H + 30.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="11">"#
    );
    let max_n = prior.entries.iter().map(|e| e.n).max().unwrap_or(1).max(10) as f32;
    let mut top = 20.0;
    for hand in Hand::BOTH {
        for is_n in [true, false] {
            let label = if is_n {
                "frames measured"
            } else {
                "σ, mean of x/y/z"
            };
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
                    let sigma_mm = e.std().element_sum() / 3.0 * 1000.0;
                    let fill = match (e.basis, is_n) {
                        (Basis::Geometric, _) => "#bbbbbb".to_string(),
                        (Basis::Interpolated, _) => "#9db4c8".to_string(),
                        (Basis::Measured, true) => {
                            colour(on_log_scale(e.n.max(1) as f32, (1.0, max_n)))
                        }
                        (Basis::Measured, false) => colour(on_log_scale(sigma_mm, SIGMA_MM)),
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
            let names_y = top + 18.0 + 5.0 * CELL_H;
            key_names(&mut svg, names_y);
            let legend_y = names_y + 16.0;
            if is_n {
                let ticks: Vec<(f32, String)> = (0..)
                    .map(|p| 10f32.powi(p))
                    .take_while(|&v| v <= max_n)
                    .map(|v| (on_log_scale(v, (1.0, max_n)), format!("{v:.0}")))
                    .collect();
                legend(&mut svg, legend_y, &ticks, "frames (log scale)");
            } else {
                let ticks: Vec<(f32, String)> = SIGMA_TICKS_MM
                    .iter()
                    .map(|&mm| (on_log_scale(mm, SIGMA_MM), format!("{mm:.0} mm")))
                    .collect();
                legend(
                    &mut svg,
                    legend_y,
                    &ticks,
                    "σ (log scale; beyond the ends, the end colours)",
                );
            }
            top += PANEL_H;
        }
    }
    let _ = writeln!(
        svg,
        r#"<text x="4" y="{:.0}">blue-grey: interpolated from neighbouring keys · grey: geometric (no data) · hover a cell for its numbers</text>"#,
        height - 8.0
    );
    svg.push_str(
        "</svg>
",
    );
    svg
}

/// The name of every C (C1 … C8) under its column, with a tick.
fn key_names(svg: &mut String, y: f32) {
    for key in Key::all().filter(|k| k.name().starts_with('C') && !k.name().starts_with("C#")) {
        let x = LEFT + (key.index() as f32 + 0.5) * CELL_W;
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{y:.1}" x2="{x:.1}" y2="{:.1}" stroke="#555"/><text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="9">{}</text>"##,
            y + 3.0,
            y + 12.0,
            key.name()
        );
    }
}

/// A colour bar with `ticks` (position 0..=1, label) and a caption.
fn legend(svg: &mut String, y: f32, ticks: &[(f32, String)], caption: &str) {
    const BAR_W: f32 = 240.0;
    const STEPS: usize = 48;
    let step = BAR_W / STEPS as f32;
    for i in 0..STEPS {
        let x = LEFT + i as f32 * step;
        let _ = writeln!(
            svg,
            r#"<rect class="legend" x="{x:.1}" y="{y:.1}" width="{:.2}" height="8" fill="{}"/>"#,
            step + 0.3,
            colour((i as f32 + 0.5) / STEPS as f32)
        );
    }
    for (at, label) in ticks {
        let x = LEFT + at * BAR_W;
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#333"/><text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="9">{label}</text>"##,
            y + 8.0,
            y + 11.0,
            y + 20.0
        );
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" font-size="9">{caption}</text>"#,
        LEFT + BAR_W + 14.0,
        y + 8.0
    );
}

/// A colour along viridis (dark blue-violet at 0, green, yellow at 1): perceptually even and
/// readable without colour vision, so neighbouring values look alike and distant ones do not.
fn colour(t: f32) -> String {
    const STOPS: [[f32; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (t as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    let c = |k: usize| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8;
    format!("#{:02x}{:02x}{:02x}", c(0), c(1), c(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rgb(hex: &str) -> [f32; 3] {
        let v = |i: usize| f32::from(u8::from_str_radix(&hex[i..i + 2], 16).unwrap());
        [v(1), v(3), v(5)]
    }

    #[test]
    fn five_and_twenty_millimetres_get_colours_far_apart() {
        let at = |mm: f32| rgb(&colour(on_log_scale(mm, SIGMA_MM)));
        let distance = |a: [f32; 3], b: [f32; 3]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f32>()
                .sqrt()
        };
        // 128 of the 441 units between black and white; the old scale (one green, by σ over
        // the largest σ, 84.5 mm on the demo corpus) put them 63 apart, both nearly dark.
        assert!(
            distance(at(5.0), at(20.0)) > 100.0,
            "{:?} {:?}",
            at(5.0),
            at(20.0)
        );
        assert!(distance(at(7.0), at(9.0)) > 20.0);
        assert_eq!(at(1.0), at(2.0), "below the scale: its end colour");
    }
}
