//! Units and time: metres inside, millimetres at the edges, frames at a rational rate.

/// Millimetres per metre.
const MM_PER_M: f32 = 1000.0;

/// Converts millimetres (as users type and read them) to metres (as Tipiano computes).
pub const fn mm_to_m(mm: f32) -> f32 {
    mm / MM_PER_M
}

/// Converts metres to millimetres for printing.
pub fn m_to_mm(m: f32) -> f32 {
    m * MM_PER_M
}

/// Rounds a time to whole milliseconds, the precision note times are written with (MIDI
/// files and PIG files carry no more).
pub fn round_to_ms(seconds: f64) -> f64 {
    (seconds * 1000.0).round() / 1000.0
}

/// A frame rate as an exact fraction, so that frame times never drift over a ten-minute piece
/// (59.94 written as a float is off by one frame every ~17 minutes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FrameRate {
    /// Frames per `den` seconds.
    pub num: u32,
    /// Seconds per `num` frames.
    pub den: u32,
}

impl FrameRate {
    /// FürElise's capture rate, NTSC 59.94 fps.
    pub const FURELISE: FrameRate = FrameRate {
        num: 60000,
        den: 1001,
    };

    /// A checked rate: both parts non-zero.
    pub fn new(num: u32, den: u32) -> Option<FrameRate> {
        (num > 0 && den > 0).then_some(FrameRate { num, den })
    }

    /// Frames per second as a float.
    pub fn fps(self) -> f64 {
        f64::from(self.num) / f64::from(self.den)
    }

    /// The time in seconds at which frame `frame` is sampled.
    pub fn time_of(self, frame: u32) -> f64 {
        f64::from(frame) * f64::from(self.den) / f64::from(self.num)
    }

    /// The first frame sampled at or after `seconds` (negative times give frame 0).
    pub fn frame_at_or_after(self, seconds: f64) -> u32 {
        let exact = seconds * self.fps();
        // A time that is a frame's own time, up to float noise, belongs to that frame.
        let rounded = exact.round();
        let frame = if (exact - rounded).abs() < 1e-6 {
            rounded
        } else {
            exact.ceil()
        };
        frame.clamp(0.0, f64::from(u32::MAX)) as u32
    }

    /// How many frames cover a recording of `seconds`: frames `0..n` have times `< seconds`.
    pub fn frames_in(self, seconds: f64) -> u32 {
        self.frame_at_or_after(seconds)
    }
}

impl std::fmt::Display for FrameRate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{} fps", self.num, self.den)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn furelise_rate_is_exact_over_ten_minutes() {
        let rate = FrameRate::FURELISE;
        assert!((rate.fps() - 59.940_059_94).abs() < 1e-8);
        // 600 s at 59.94 fps is 35964.03... frames: the 35965th frame (index 35964) is the last.
        assert_eq!(rate.frames_in(600.0), 35965);
        assert_eq!(rate.frame_at_or_after(rate.time_of(35964)), 35964);
        assert!(rate.time_of(35964) < 600.0);
    }

    #[test]
    fn millimetres_round_trip() {
        assert!((mm_to_m(-1.19) + 0.00119).abs() < 1e-9);
        assert!((m_to_mm(0.01038) - 10.38).abs() < 1e-4);
    }
}
