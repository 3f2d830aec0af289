//! Whole pieces through fixed-length networks: 480-frame windows at a stride of 240, cut here,
//! run, and stitched back with centre weighting; and the zero-phase low-pass filter that
//! smooths the stitched result.
//!
//! Training (`tipiano synth windows`) and inference cut windows with the same [`starts`] and
//! [`cut`], so a network never sees a window in one way and runs on it in another.

/// Frames per window (the paper's 480: about 8 s at 59.94 fps).
pub const LEN: usize = 480;
/// Frames between window starts: every frame is in two windows, away from the ends.
pub const STRIDE: usize = 240;

/// Where the windows of an `n`-frame piece start: every [`STRIDE`] frames, and one more so the
/// last window ends on the last frame. A piece shorter than [`LEN`] has one window, padded.
pub fn starts(n: usize) -> Vec<usize> {
    if n <= LEN {
        return vec![0];
    }
    let mut out: Vec<usize> = (0..=n - LEN).step_by(STRIDE).collect();
    if out.last() != Some(&(n - LEN)) {
        out.push(n - LEN);
    }
    out
}

/// The window of `values` starting at `start`, [`LEN`] long; past the end the last value is
/// repeated (a short piece holds still after its last frame).
pub fn cut<T: Copy>(values: &[T], start: usize) -> Vec<T> {
    let last = *values.last().expect("a piece has frames");
    (start..start + LEN)
        .map(|t| values.get(t).copied().unwrap_or(last))
        .collect()
}

/// Weight of a window's frame `t` in the stitched result: a raised sine, highest at the centre,
/// so that where two windows overlap each frame comes mostly from the window that saw more
/// around it. Never zero, so the frames only one window covers (the ends) keep it.
fn weight(t: usize) -> f32 {
    let s = (std::f32::consts::PI * (t as f32 + 0.5) / LEN as f32).sin();
    (s * s).max(1e-3)
}

/// Accumulates windows of `W`-wide rows into a whole piece.
pub struct Stitcher<const W: usize> {
    sum: Vec<[f32; W]>,
    weight: Vec<f32>,
}

impl<const W: usize> Stitcher<W> {
    /// For an `n`-frame piece.
    pub fn new(n: usize) -> Self {
        Stitcher {
            sum: vec![[0.0; W]; n],
            weight: vec![0.0; n],
        }
    }

    /// Adds the window that starts at `start` (its rows past the piece's end are dropped).
    pub fn add(&mut self, start: usize, rows: &[[f32; W]]) {
        for (t, row) in rows.iter().enumerate() {
            let Some(sum) = self.sum.get_mut(start + t) else {
                break;
            };
            let w = weight(t);
            for (s, v) in sum.iter_mut().zip(row) {
                *s += w * v;
            }
            self.weight[start + t] += w;
        }
    }

    /// The weighted mean per frame. Every frame must have been covered by a window.
    pub fn finish(self) -> Vec<[f32; W]> {
        self.sum
            .into_iter()
            .zip(self.weight)
            .map(|(s, w)| {
                assert!(w > 0.0, "every frame lies in a window of `starts`");
                s.map(|v| v / w)
            })
            .collect()
    }
}

/// A second-order Butterworth low-pass, run forwards and backwards (zero phase, fourth order
/// in effect), with odd reflection at both ends so the ends do not droop.
#[derive(Clone, Copy, Debug)]
pub struct LowPass {
    b: [f64; 3],
    a: [f64; 2],
}

impl LowPass {
    /// Cut-off `cutoff_hz` at sampling rate `fps`.
    pub fn new(cutoff_hz: f64, fps: f64) -> LowPass {
        let k = (std::f64::consts::PI * cutoff_hz / fps).tan();
        let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
        let b0 = k * k * norm;
        LowPass {
            b: [b0, 2.0 * b0, b0],
            a: [
                2.0 * (k * k - 1.0) * norm,
                (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm,
            ],
        }
    }

    fn pass(&self, x: &mut [f64]) {
        let (mut x1, mut x2, mut y1, mut y2) = (x[0], x[0], x[0], x[0]);
        for v in x.iter_mut() {
            let y =
                self.b[0] * *v + self.b[1] * x1 + self.b[2] * x2 - self.a[0] * y1 - self.a[1] * y2;
            x2 = x1;
            x1 = *v;
            y2 = y1;
            y1 = y;
            *v = y;
        }
    }

    /// `values` filtered forwards and backwards.
    pub fn filter(&self, values: &[f32]) -> Vec<f32> {
        let n = values.len();
        if n < 3 {
            return values.to_vec();
        }
        let pad = (n - 1).min(60);
        let (first, last) = (f64::from(values[0]), f64::from(values[n - 1]));
        let mut x: Vec<f64> = Vec::with_capacity(n + 2 * pad);
        x.extend((1..=pad).rev().map(|i| 2.0 * first - f64::from(values[i])));
        x.extend(values.iter().map(|&v| f64::from(v)));
        x.extend((1..=pad).map(|i| 2.0 * last - f64::from(values[n - 1 - i])));
        self.pass(&mut x);
        x.reverse();
        self.pass(&mut x);
        x.reverse();
        x[pad..pad + n].iter().map(|&v| v as f32).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_cover_every_frame_and_the_last_ends_on_the_last_frame() {
        assert_eq!(starts(100), vec![0]);
        assert_eq!(starts(480), vec![0]);
        assert_eq!(starts(481), vec![0, 1]);
        assert_eq!(starts(960), vec![0, 240, 480]);
        assert_eq!(starts(1000), vec![0, 240, 480, 520]);
        let short = cut(&[1, 2, 3], 0);
        assert_eq!(short.len(), LEN);
        assert_eq!(&short[..4], &[1, 2, 3, 3]);
    }

    #[test]
    fn stitching_windows_of_one_signal_gives_that_signal_back() {
        let n = 1000;
        let signal: Vec<[f32; 2]> = (0..n)
            .map(|t| [t as f32, (t as f32 * 0.01).sin()])
            .collect();
        let mut s = Stitcher::<2>::new(n);
        for start in starts(n) {
            s.add(start, &cut(&signal, start));
        }
        for (a, b) in s.finish().iter().zip(&signal) {
            assert!((a[0] - b[0]).abs() < 1e-3 && (a[1] - b[1]).abs() < 1e-5);
        }
    }

    #[test]
    fn where_windows_disagree_the_centre_of_a_window_wins() {
        let n = 720; // windows at 0 and 240: frames 240..480 are in both
        let mut s = Stitcher::<1>::new(n);
        s.add(0, &vec![[0.0]; LEN]);
        s.add(240, &vec![[1.0]; LEN]);
        let out = s.finish();
        assert!(
            out[245][0] < 0.01,
            "near the first window's centre: {}",
            out[245][0]
        );
        assert!((out[360][0] - 0.5).abs() < 0.01, "halfway: {}", out[360][0]);
        assert!(out[475][0] > 0.99);
        // Monotone across the overlap: no seam.
        assert!(out[240..480].windows(2).all(|w| w[1][0] >= w[0][0]));
    }

    #[test]
    fn the_low_pass_keeps_slow_motion_and_removes_jitter_without_delay() {
        let fps = 60000.0 / 1001.0;
        let lp = LowPass::new(6.0, fps);
        let n = 600;
        let slow: Vec<f32> = (0..n)
            .map(|t| (2.0 * std::f32::consts::PI * 0.5 * t as f32 / fps as f32).sin())
            .collect();
        let jitter: Vec<f32> = (0..n)
            .map(|t| if t % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let mixed: Vec<f32> = slow.iter().zip(&jitter).map(|(a, b)| a + b).collect();
        let out = lp.filter(&mixed);
        // Away from the ends, where the reflected padding meets the jitter.
        let worst = out[30..n - 30]
            .iter()
            .zip(&slow[30..n - 30])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(worst < 0.01, "{worst}");
        // A constant stays exactly where it is, ends included.
        assert!(lp.filter(&[0.3; 50]).iter().all(|v| (v - 0.3).abs() < 1e-6));
    }
}
