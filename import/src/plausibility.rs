//! Is imported motion where the keys are? Every import of motion asks before it writes
//! anything: joints read in another frame than the meshes (turned, mirrored, in millimetres)
//! put the fingertips nowhere near the keys the MIDI says sound, and every score computed from
//! such a dataset would be silently wrong.
//!
//! The measure: at each note's onset, the distance from the nearest fingertip (of either hand)
//! to the sounding key's top surface — zero over the key's outline at its top, else the
//! straight-line gap — taking the smallest over the first [`WINDOW_S`] of the note, since
//! capture lags the MIDI by a few frames. A note is *reached* when that distance is at most
//! [`NEAR_M`]; motion is plausible when at least [`MIN_REACHED`] of the notes are reached.
//!
//! Why these numbers: real markerless capture puts a pressing fingertip within 10–20 mm of
//! its key (FürElise's capture error is ~10 mm, the simulated corpus' 9.4 mm), so 30 mm is
//! a wide margin; and a half of the notes leaves room for wrong-hand MIDI, sustained notes
//! and capture dropouts, while joints in a turned frame reach almost none (they land 20–30 cm
//! away).

use data_schema::keyboard::Keyboard;
use data_schema::tables::motion::Motion;
use data_schema::tables::notes::Note;
use data_schema::units::{FrameRate, m_to_mm};
use data_schema::{Finger, Hand, Joint};
use glam::Vec3;

/// A note is reached when a fingertip comes this close to its key's top, metres.
pub const NEAR_M: f32 = 0.030;
/// How much of a note, from its onset, is looked at, seconds.
pub const WINDOW_S: f64 = 0.100;
/// The share of notes that must be reached.
pub const MIN_REACHED: f64 = 0.5;

/// How near the fingertips came to the sounding keys.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reach {
    /// Notes looked at (those inside the motion).
    pub notes: usize,
    /// Of those, reached.
    pub reached: usize,
    /// Sum over the notes of the nearest fingertip's distance to the key top, metres.
    pub distance_sum: f64,
    /// Sum over the notes of that fingertip's height above the key top, metres.
    pub height_sum: f64,
}

impl Reach {
    /// Adds another piece's figures.
    pub fn add(&mut self, other: Reach) {
        self.notes += other.notes;
        self.reached += other.reached;
        self.distance_sum += other.distance_sum;
        self.height_sum += other.height_sum;
    }

    /// The share of notes reached (1 without notes: nothing contradicts the motion).
    pub fn share(&self) -> f64 {
        if self.notes == 0 {
            1.0
        } else {
            self.reached as f64 / self.notes as f64
        }
    }

    /// `None` when plausible; else what looked wrong, in words a user can act on.
    pub fn problem(&self) -> Option<String> {
        if self.share() >= MIN_REACHED {
            return None;
        }
        let n = self.notes as f64;
        Some(format!(
            "at note onsets the nearest fingertip is {:.0} mm from the sounding key on average \
             (at {:+.0} mm from the height of its top), and only {:.0} % of {} notes have a fingertip within \
             {:.0} mm of their key (at least {:.0} % expected): are the joints in another frame \
             than the key meshes? (they can be imported anyway, unchecked, where that is asked for)",
            1000.0 * self.distance_sum / n,
            1000.0 * self.height_sum / n,
            100.0 * self.share(),
            self.notes,
            m_to_mm(NEAR_M),
            100.0 * MIN_REACHED
        ))
    }
}

/// How near `motion`'s fingertips come to the keys of `notes` (one piece), on `keyboard`
/// (the piano the motion was captured over, white key tops at `z = 0`).
pub fn reach(motion: &Motion, notes: &[Note], keyboard: &Keyboard, fps: FrameRate) -> Reach {
    let tips: Vec<(Hand, Joint)> = Hand::BOTH
        .into_iter()
        .flat_map(|h| Finger::ALL.map(|f| (h, Joint::tip(f))))
        .collect();
    let mut out = Reach::default();
    for note in notes {
        let first = fps.frame_at_or_after(note.onset_s) as usize;
        if first >= motion.n_frames() {
            continue;
        }
        let end_s = note.offset_s.min(note.onset_s + WINDOW_S);
        let last = (fps.frame_at_or_after(end_s) as usize)
            .max(first + 1)
            .min(motion.n_frames());
        let shape = keyboard.key(note.key);
        let mut best: Option<(f32, f32)> = None;
        for frame in first..last {
            for &(hand, joint) in &tips {
                let Some(p) = motion.position(hand, frame, joint) else {
                    continue;
                };
                let d = distance_to_top(p, shape);
                if best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, p.z - shape.top_z));
                }
            }
        }
        let Some((distance, height)) = best else {
            continue;
        };
        out.notes += 1;
        out.reached += usize::from(distance <= NEAR_M);
        out.distance_sum += f64::from(distance);
        out.height_sum += f64::from(height);
    }
    out
}

/// The gap between `p` and the key's top surface: its outline at its rest height.
fn distance_to_top(p: Vec3, shape: &data_schema::keyboard::KeyShape) -> f32 {
    let xy = p.truncate();
    let across = if shape.outline.contains(xy) {
        0.0
    } else {
        shape.outline.distance(xy)
    };
    across.hypot(p.z - shape.top_z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::Key;
    use data_schema::PieceId;

    /// Both hands' tips at `tip(frame, hand, finger)`, every other joint at the wrist's place.
    fn motion(frames: usize, tip: impl Fn(usize, Hand, Finger) -> Vec3) -> Motion {
        let joints: Vec<Joint> = Joint::all().collect();
        let hand = |h: Hand| -> Vec<Vec3> {
            (0..frames)
                .flat_map(|f| {
                    joints
                        .iter()
                        .map(|&j| {
                            Finger::ALL
                                .into_iter()
                                .find(|&finger| Joint::tip(finger) == j)
                                .map_or(Vec3::new(0.25, 0.5, 0.06), |finger| tip(f, h, finger))
                        })
                        .collect::<Vec<_>>()
                })
                .collect()
        };
        Motion::new(joints.clone(), hand(Hand::Left), hand(Hand::Right)).unwrap()
    }

    #[test]
    fn a_thumb_on_its_key_reaches_it_and_the_same_motion_turned_does_not() {
        let fps = FrameRate::FURELISE;
        let keyboard = Keyboard::standard();
        let c4 = keyboard.key(Key::C4);
        let on_c4 = Vec3::new(0.12, c4.centre_y(), -0.004);
        let notes: Vec<Note> = (0..4)
            .map(|i| Note {
                piece_id: PieceId::new("p").unwrap(),
                note_id: i,
                onset_s: 0.5 + f64::from(i),
                offset_s: 0.9 + f64::from(i),
                key: Key::C4,
                velocity: 64,
                hand: Some(Hand::Right),
            })
            .collect();
        let frames = fps.frames_in(5.0) as usize;
        let resting = motion(frames, |_, h, f| {
            if h == Hand::Right && f == Finger::Thumb {
                on_c4
            } else {
                Vec3::new(0.12, 0.3 + 0.02 * f.number() as f32, 0.015)
            }
        });
        let r = reach(&resting, &notes, &keyboard, fps);
        assert_eq!((r.notes, r.reached), (4, 4));
        assert!(r.problem().is_none());
        // The same joints read as if they were Y-up like the meshes: (x, y, z) -> (x, -z, y).
        let turned = motion(frames, |_, h, f| {
            let p = if h == Hand::Right && f == Finger::Thumb {
                on_c4
            } else {
                Vec3::new(0.12, 0.3 + 0.02 * f.number() as f32, 0.015)
            };
            Vec3::new(p.x, -p.z, p.y)
        });
        let r = reach(&turned, &notes, &keyboard, fps);
        assert_eq!(r.reached, 0);
        let problem = r.problem().expect("refused");
        assert!(problem.contains("another frame"), "{problem}");
    }
}
