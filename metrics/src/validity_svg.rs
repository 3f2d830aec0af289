//! `metrics validity --svg`: one piece's checks drawn over time, per hand, each with its
//! threshold, so that a reader sees where a motion stops being a hand's before reading the
//! moments. Each pixel column shows the worst of the frames it covers (the nearest, for the
//! hands apart), so a one-frame breach of a ten-minute piece still shows.

use crate::validity::{PieceSeries, SERIES_APART_MM, Thresholds};
use data_schema::Hand;
use data_schema::units::FrameRate;
use std::fmt::Write;

/// Width of the drawing area, px.
const PLOT_W: f32 = 1100.0;
/// Left margin (the panels' scales), px.
const LEFT: f32 = 64.0;
/// Height of a panel, px.
const PANEL_H: f32 = 64.0;
/// Space above each panel for its title, px.
const TITLE_H: f32 = 22.0;
/// Height of the joint-limit strip, px.
const STRIP_H: f32 = 14.0;
/// Breach colour.
const RED: &str = "#c62828";

/// One panel: a figure frame by frame, its threshold, which side of it is a breach.
struct Panel<'a> {
    title: String,
    values: &'a [f32],
    threshold: f32,
    /// The most the scale shows (larger values are drawn at the top).
    top: f32,
    /// Whether a value below the threshold breaks it (the hands apart) rather than above.
    below_breaks: bool,
}

/// The SVG of `series` of `piece` (the motion named `motion`), checked against `limits`.
pub fn render(
    series: &PieceSeries,
    piece: &str,
    motion: &str,
    limits: &Thresholds,
    rate: FrameRate,
) -> String {
    let n = series.apart_mm.len();
    let mut body = String::new();
    let mut y = 34.0;
    for (hand, s) in Hand::BOTH.iter().zip(&series.hands) {
        let Some(s) = s else {
            let _ = writeln!(
                body,
                r#"<text x="{LEFT}" y="{}">{} hand: not drawn (fewer than 21 joints; the report checks its speed and keys)</text>"#,
                y + 14.0,
                hand.word()
            );
            y += TITLE_H + 10.0;
            continue;
        };
        let word = hand.word();
        let panels = [
            Panel {
                title: format!("{word} hand: the bone most changed from the hand's, %"),
                values: &s.bone_pct,
                threshold: limits.bone_share * 100.0,
                top: 20.0,
                below_breaks: false,
            },
            Panel {
                title: format!("{word} hand: the fastest joint, m/s"),
                values: &s.speed_m_s,
                threshold: limits.speed_m_s,
                top: 20.0,
                below_breaks: false,
            },
            Panel {
                title: format!("{word} hand: the deepest fingertip inside a key, mm"),
                values: &s.key_mm,
                threshold: limits.key_depth_m * 1000.0,
                top: 20.0,
                below_breaks: false,
            },
        ];
        for p in &panels {
            panel(&mut body, p, y);
            y += TITLE_H + PANEL_H + 8.0;
        }
        strip(
            &mut body,
            &format!("{word} hand: beyond the joint limits"),
            &s.broken,
            y,
        );
        y += TITLE_H + STRIP_H + 12.0;
    }
    let apart = Panel {
        title: "the two hands: their closest joints, mm".into(),
        values: &series.apart_mm,
        threshold: limits.hands_apart_m * 1000.0,
        top: SERIES_APART_MM,
        below_breaks: true,
    };
    panel(&mut body, &apart, y);
    y += TITLE_H + PANEL_H;
    let axis_y = y + 4.0;
    time_axis(&mut body, n, rate, axis_y);
    let height = axis_y + 36.0;
    let width = LEFT + PLOT_W + 24.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(
        svg,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{LEFT}" y="18" font-size="14">validity of {} in piece {} ({n} frames): each pixel column the worst of its frames; dashed, the threshold; red, beyond it</text>"#,
        escape(motion),
        escape(piece)
    );
    svg.push_str(&body);
    svg.push_str("</svg>\n");
    svg
}

/// The worst value of each pixel column's frames (the least where `least`).
fn columns(values: &[f32], least: bool) -> Vec<f32> {
    let n = values.len();
    let cols = (PLOT_W as usize).min(n.max(1));
    (0..cols)
        .map(|c| {
            let (a, b) = (c * n / cols, ((c + 1) * n / cols).max(c * n / cols + 1));
            let frames = values[a.min(n)..b.min(n)].iter().copied();
            if least {
                frames.fold(f32::INFINITY, f32::min)
            } else {
                frames.fold(0.0, f32::max)
            }
        })
        .collect()
}

/// One panel at `y` (its title's top).
fn panel(svg: &mut String, p: &Panel, y: f32) {
    let top = y + TITLE_H;
    let base = top + PANEL_H;
    let cols = columns(p.values, p.below_breaks);
    let breaks = |v: f32| {
        if p.below_breaks {
            v < p.threshold
        } else {
            v > p.threshold
        }
    };
    let n_break = p.values.iter().filter(|&&v| breaks(v)).count();
    let _ = writeln!(
        svg,
        r#"<text x="{LEFT}" y="{:.1}">{} — {n_break} frames beyond {:.0}</text>"#,
        y + 15.0,
        escape(&p.title),
        p.threshold
    );
    let _ = writeln!(
        svg,
        r##"<rect x="{LEFT}" y="{top:.1}" width="{PLOT_W}" height="{PANEL_H}" fill="#fafafa" stroke="#bbb"/>"##
    );
    let scale = |v: f32| base - (v.clamp(0.0, p.top) / p.top) * PANEL_H;
    for (v, label_at) in [(0.0, base), (p.top, top)] {
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{v}</text>"#,
            LEFT - 4.0,
            label_at + 4.0
        );
    }
    let width = PLOT_W / cols.len().max(1) as f32;
    let mut line = String::new();
    for (c, &v) in cols.iter().enumerate() {
        let x = LEFT + (c as f32 + 0.5) * width;
        if breaks(v) {
            let (from, to) = if p.below_breaks {
                (top, scale(v))
            } else {
                (base, scale(v))
            };
            let _ = writeln!(
                svg,
                r#"<line x1="{x:.1}" y1="{from:.1}" x2="{x:.1}" y2="{to:.1}" stroke="{RED}" stroke-width="{:.2}"/>"#,
                width.max(1.0)
            );
        }
        let _ = write!(line, "{x:.1},{:.1} ", scale(v));
    }
    let _ = writeln!(
        svg,
        r##"<polyline points="{}" fill="none" stroke="#37474f" stroke-width="1"/>"##,
        line.trim_end()
    );
    let ty = scale(p.threshold);
    let _ = writeln!(
        svg,
        r#"<line x1="{LEFT}" y1="{ty:.1}" x2="{:.1}" y2="{ty:.1}" stroke="{RED}" stroke-dasharray="5,4"/><text x="{:.1}" y="{:.1}" fill="{RED}">{:.0}</text>"#,
        LEFT + PLOT_W,
        LEFT + PLOT_W + 3.0,
        ty + 4.0,
        p.threshold
    );
}

/// The frames where a flag is set, as red ticks on a strip at `y`.
fn strip(svg: &mut String, title: &str, flags: &[bool], y: f32) {
    let top = y + TITLE_H;
    let n_set = flags.iter().filter(|&&f| f).count();
    let _ = writeln!(
        svg,
        r##"<text x="{LEFT}" y="{:.1}">{} — {n_set} frames</text><rect x="{LEFT}" y="{top:.1}" width="{PLOT_W}" height="{STRIP_H}" fill="#fafafa" stroke="#bbb"/>"##,
        y + 15.0,
        escape(title)
    );
    let as_f32: Vec<f32> = flags.iter().map(|&f| f32::from(u8::from(f))).collect();
    let cols = columns(&as_f32, false);
    let width = PLOT_W / cols.len().max(1) as f32;
    for (c, &v) in cols.iter().enumerate() {
        if v > 0.0 {
            let x = LEFT + (c as f32 + 0.5) * width;
            let _ = writeln!(
                svg,
                r#"<line x1="{x:.1}" y1="{top:.1}" x2="{x:.1}" y2="{:.1}" stroke="{RED}" stroke-width="{:.2}"/>"#,
                top + STRIP_H,
                width.max(1.0)
            );
        }
    }
}

/// Seconds along the bottom, at a round step giving about ten ticks.
fn time_axis(svg: &mut String, n: usize, rate: FrameRate, y: f32) {
    let total_s = rate.time_of(n as u32).max(1e-3);
    let step = [1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 60.0, 120.0, 300.0]
        .into_iter()
        .find(|s| total_s / s <= 12.0)
        .unwrap_or(600.0);
    let mut t = 0.0;
    while t <= total_s {
        let x = LEFT + (t / total_s) as f32 * PLOT_W;
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{y:.1}" x2="{x:.1}" y2="{:.1}" stroke="#555"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{t:.0}</text>"##,
            y + 5.0,
            y + 17.0
        );
        t += step;
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">time, s</text>"#,
        LEFT + PLOT_W / 2.0,
        y + 31.0
    );
}

/// `text` safe inside SVG text.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validity::{HandSeries, THRESHOLDS};

    #[test]
    fn a_breach_of_one_frame_in_a_long_piece_is_drawn_in_red_where_it_happens() {
        // Ten minutes at 59.94 fps: 35 964 frames, 33 to a pixel column; the left hand's
        // fastest joint breaks the limit in frame 18 000 alone, halfway.
        let n = 35_964;
        let mut speed = vec![1.0; n];
        speed[18_000] = 9.0;
        let hand = HandSeries {
            bone_pct: vec![1.0; n],
            speed_m_s: speed,
            key_mm: vec![0.0; n],
            broken: vec![false; n],
        };
        let series = PieceSeries {
            hands: [Some(hand), None],
            apart_mm: vec![SERIES_APART_MM; n],
        };
        let rate = FrameRate::new(60000, 1001).unwrap();
        let svg = render(&series, "p&1", "synthesized", &THRESHOLDS, rate);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("piece p&amp;1"));
        assert!(svg.contains("the fastest joint, m/s — 1 frames beyond 5"));
        assert!(svg.contains("right hand: not drawn"));
        // One red bar in the panels, at the middle of the plot (x ≈ 64 + 550).
        let bars: Vec<f32> = svg
            .lines()
            .filter(|l| l.starts_with("<line") && l.contains(RED) && !l.contains("dasharray"))
            .map(|l| {
                let x = l.split("x1=\"").nth(1).unwrap().split('"').next().unwrap();
                x.parse().unwrap()
            })
            .collect();
        assert_eq!(bars.len(), 1, "{bars:?}");
        assert!((bars[0] - (LEFT + PLOT_W / 2.0)).abs() < 2.0, "{bars:?}");
    }
}
