//! Capture noise: what markerless motion capture does to true hand motion.
//!
//! The paper names four effects of FürElise's capture: per-frame jitter, vertical displacement
//! (fingertips hovering above the keys they press), horizontal displacement (tips between keys),
//! and temporal misalignment between motion and MIDI; all worse in long and demanding passages.
//! Each effect here is a parameter of a [`NoiseModel`], read from a JSON file whose fields
//! `corpus/README.md` documents; `presets/furelise.json` is calibrated with `metrics f1`.
//!
//! A markerless capture is a fitted, refined and smoothed hand model, so its errors are
//! correlated in time, not white: displacements are slow Ornstein–Uhlenbeck processes seen
//! through the capture's own smoothing ([`NoiseModel::smoothing_s`]: two one-pole low-passes,
//! so the error has no per-frame jumps and its acceleration stays near the hand's own), moving
//! the whole hand rigidly plus a smaller per-finger part that grows from knuckle to tip, so
//! that captured hands keep their shape as a fitted model would. Now and then the tracker
//! loses a finger or the hand for a moment ([`Failures`]): an offset that swells and fades
//! within a fraction of a second. A residual white jitter is left configurable (0 in the
//! preset). A demand factor scales all of them by difficulty, by the local note rate and by
//! time into the piece.

use crate::rng::Rng;
use data_schema::Joint;
use data_schema::units::FrameRate;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A slowly wandering offset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drift {
    /// Mean offset, millimetres; 0 when left out (a positive vertical mean makes tips float
    /// above the keys, as markerless tips do).
    #[serde(default)]
    pub mean_mm: f64,
    /// Standard deviation around the mean, millimetres.
    pub sd_mm: f64,
    /// How long the offset persists, seconds.
    pub time_constant_s: f64,
}

/// Temporal misalignment of motion against MIDI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeOffset {
    /// Standard deviation of the offset, milliseconds.
    pub sd_ms: f64,
    /// How long it persists, seconds.
    pub time_constant_s: f64,
}

/// How demand scales the noise: factor = 1 + per_level·(difficulty − 2)
/// + per_note_per_s·(notes per second around t) + per_minute·(minutes into the piece).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Demand {
    /// Per Henle level above 2.
    pub per_level: f64,
    /// Per note per second (both hands, 2 s window).
    pub per_note_per_s: f64,
    /// Per minute into the piece.
    pub per_minute: f64,
}

/// Short tracking failures: a finger (or the whole hand) pulled away and back.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Failures {
    /// How often one starts, per hand and minute (times the demand factor).
    pub per_minute: f64,
    /// Typical size of the offset at its peak, millimetres (each one 0.5–1.5 times it).
    pub offset_mm: f64,
    /// Typical duration, seconds (each one 0.5–1.5 times it), the offset rising and falling
    /// smoothly over it.
    pub duration_s: f64,
}

impl Failures {
    /// None at all (a noise file that leaves `failures` out).
    pub const NONE: Failures = Failures {
        per_minute: 0.0,
        offset_mm: 0.0,
        duration_s: 0.2,
    };
}

impl Default for Failures {
    fn default() -> Failures {
        Failures::NONE
    }
}

/// Parameters of the capture noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseModel {
    /// White noise per joint and axis, standard deviation, millimetres.
    pub jitter_mm: f64,
    /// Time constant of the capture's temporal smoothing, seconds: every displacement passes
    /// through two one-pole low-passes of it (its spread kept as configured). 0 (the default
    /// when left out): none, the displacements are raw Ornstein–Uhlenbeck paths.
    #[serde(default)]
    pub smoothing_s: f64,
    /// Vertical displacement of the whole hand.
    pub vertical: Drift,
    /// Horizontal displacement of the whole hand (along the keyboard; half as much front–back).
    pub horizontal: Drift,
    /// Displacement of each finger on its own, all axes, full at the tip.
    pub finger: Drift,
    /// Short tracking failures (none when left out).
    #[serde(default)]
    pub failures: Failures,
    /// Motion shifted in time against the MIDI.
    pub time_offset: TimeOffset,
    /// Worse in long and demanding passages.
    pub demand: Demand,
}

const FURELISE: &str = include_str!("../presets/furelise.json");

/// The largest noise model read: 1 MiB of JSON (the FürElise preset is under 2 KiB).
const CAP: data_schema::input::Cap = data_schema::input::Cap::mib(1, "a noise model (JSON)");

impl NoiseModel {
    /// The preset calibrated to FürElise's capture.
    pub fn furelise() -> NoiseModel {
        serde_json::from_str(FURELISE).expect("the embedded preset parses")
    }

    /// `furelise`, `none`, or a JSON file.
    pub fn load(spec: &str) -> Result<Option<NoiseModel>, String> {
        match spec {
            "furelise" => Ok(Some(NoiseModel::furelise())),
            "none" => Ok(None),
            path => {
                let text = data_schema::input::read_to_string(Path::new(path), CAP)
                    .map_err(|e| e.to_string())?;
                let model: NoiseModel = serde_json::from_str(&text)
                    .map_err(|e| format!("{path}, line {} column {}: {e}", e.line(), e.column()))?;
                model.check().map_err(|e| format!("{path}: {e}"))?;
                Ok(Some(model))
            }
        }
    }

    fn check(&self) -> Result<(), String> {
        let values = [
            ("jitter_mm", self.jitter_mm),
            ("smoothing_s", self.smoothing_s),
            ("failures.per_minute", self.failures.per_minute),
            ("failures.offset_mm", self.failures.offset_mm),
            ("vertical.sd_mm", self.vertical.sd_mm),
            ("horizontal.sd_mm", self.horizontal.sd_mm),
            ("finger.sd_mm", self.finger.sd_mm),
            ("time_offset.sd_ms", self.time_offset.sd_ms),
            ("demand.per_level", self.demand.per_level),
            ("demand.per_note_per_s", self.demand.per_note_per_s),
            ("demand.per_minute", self.demand.per_minute),
        ];
        for (name, v) in values {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("field `{name}`: {v} must be a finite number ≥ 0"));
            }
        }
        for (name, tc) in [
            ("vertical.time_constant_s", self.vertical.time_constant_s),
            (
                "horizontal.time_constant_s",
                self.horizontal.time_constant_s,
            ),
            ("finger.time_constant_s", self.finger.time_constant_s),
            (
                "time_offset.time_constant_s",
                self.time_offset.time_constant_s,
            ),
            ("failures.duration_s", self.failures.duration_s),
        ] {
            if !(tc.is_finite() && tc > 0.0) {
                return Err(format!("field `{name}`: {tc} must be > 0"));
            }
        }
        if !self.vertical.mean_mm.is_finite() {
            return Err("field `vertical.mean_mm` must be finite".into());
        }
        Ok(())
    }

    /// The captured version of `truth` (one hand, frame-major), given the demand factor of
    /// every frame.
    pub fn apply(
        &self,
        truth: &[[Vec3; Joint::COUNT]],
        demand: &[f64],
        fps: FrameRate,
        rng: &mut Rng,
    ) -> Vec<[Vec3; Joint::COUNT]> {
        let n = truth.len();
        let dt = 1.0 / fps.fps();
        let smoothing = self.smoothing_s;
        let mut drift = |d: Drift| Smooth::new(d, smoothing, dt, rng);
        let mut vertical = drift(self.vertical);
        let mut horizontal = [drift(self.horizontal), drift(self.horizontal)];
        let mut fingers: [[Smooth; 3]; 5] =
            std::array::from_fn(|_| std::array::from_fn(|_| drift(self.finger)));
        // The time offset is an OU process too, in milliseconds.
        let time = self.time_offset;
        let mut shift = drift(Drift {
            mean_mm: 0.0,
            sd_mm: time.sd_ms,
            time_constant_s: time.time_constant_s,
        });
        let failures = failure_offsets(&self.failures, demand, dt, rng);
        let mm = 0.001;
        (0..n)
            .map(|i| {
                let k = demand[i] as f32;
                // Temporal misalignment: sample the truth a little earlier or later.
                let at =
                    (i as f64 + shift.step(rng) * 0.001 * k as f64 / dt).clamp(0.0, (n - 1) as f64);
                let (lo, frac) = (at.floor() as usize, (at - at.floor()) as f32);
                let hi = (lo + 1).min(n - 1);
                let hand = Vec3::new(
                    0.5 * horizontal[0].step(rng) as f32,
                    horizontal[1].step(rng) as f32,
                    vertical.step(rng) as f32,
                ) * mm
                    * k
                    + failures[i].hand;
                let mut frame = [Vec3::ZERO; Joint::COUNT];
                let finger_offsets: [Vec3; 5] = std::array::from_fn(|f| {
                    let [x, y, z] = &mut fingers[f];
                    Vec3::new(x.step(rng) as f32, y.step(rng) as f32, z.step(rng) as f32) * mm * k
                        + failures[i].finger[f]
                });
                for j in Joint::all() {
                    let p = truth[lo][j.index()].lerp(truth[hi][j.index()], frac);
                    let own = j.part().map_or(Vec3::ZERO, |(finger, segment)| {
                        finger_offsets[finger.number() as usize - 1]
                            * ((segment as usize + 1) as f32 / 4.0)
                    });
                    let jitter = if self.jitter_mm > 0.0 {
                        Vec3::new(
                            rng.normal() as f32,
                            rng.normal() as f32,
                            rng.normal() as f32,
                        ) * (self.jitter_mm * mm as f64) as f32
                            * k
                    } else {
                        Vec3::ZERO
                    };
                    frame[j.index()] = p + hand + own + jitter;
                }
                frame
            })
            .collect()
    }
}

/// What the tracking failures add at one frame: to the whole hand, and to each finger (full
/// at the tip, as a finger's drift), metres.
#[derive(Clone, Copy, Default)]
struct FailureOffset {
    hand: Vec3,
    finger: [Vec3; 5],
}

/// The tracking failures of one hand, frame by frame: each starts at random (rate times the
/// demand), takes a finger (or, one time in four, the whole hand) off by an offset in a random
/// direction that swells and fades as sin² over its duration; one at a time.
fn failure_offsets(
    failures: &Failures,
    demand: &[f64],
    dt: f64,
    rng: &mut Rng,
) -> Vec<FailureOffset> {
    let mut out = vec![FailureOffset::default(); demand.len()];
    if failures.per_minute <= 0.0 || failures.offset_mm <= 0.0 {
        return out;
    }
    let mut i = 0;
    while i < demand.len() {
        if !rng.chance(failures.per_minute / 60.0 * dt * demand[i]) {
            i += 1;
            continue;
        }
        let frames = ((failures.duration_s * rng.uniform(0.5, 1.5) / dt).round() as usize).max(2);
        let size = (failures.offset_mm * rng.uniform(0.5, 1.5) * 0.001) as f32;
        let direction = Vec3::new(
            rng.normal() as f32,
            rng.normal() as f32,
            rng.normal() as f32,
        )
        .normalize_or(Vec3::Z);
        let target = if rng.chance(0.25) {
            None
        } else {
            Some(rng.int(0, 4) as usize)
        };
        for (u, offset) in out[i..].iter_mut().take(frames).enumerate() {
            let envelope = (std::f64::consts::PI * u as f64 / frames as f64)
                .sin()
                .powi(2) as f32;
            let v = direction * size * envelope;
            match target {
                None => offset.hand = v,
                Some(f) => offset.finger[f] = v,
            }
        }
        i += frames;
    }
    out
}

/// A displacement as the capture reports it: an Ornstein–Uhlenbeck path through two one-pole
/// low-passes of time constant `smoothing_s`, the path's spread raised so that the smoothed
/// one keeps the configured standard deviation.
struct Smooth {
    ou: Ou,
    /// Weight of the new value in each low-pass (1: no smoothing).
    k: f64,
    y: [f64; 2],
}

impl Smooth {
    fn new(drift: Drift, smoothing_s: f64, dt: f64, rng: &mut Rng) -> Smooth {
        let (k, keep) = if smoothing_s > 0.0 {
            // Stationary variance of an OU of rate a through two low-passes of rate b: the
            // integral of its spectrum, b(a + 2b) / (2 (a + b)²) of the OU's.
            let (a, b) = (1.0 / drift.time_constant_s, 1.0 / smoothing_s);
            (
                1.0 - (-dt / smoothing_s).exp(),
                b * (a + 2.0 * b) / (2.0 * (a + b).powi(2)),
            )
        } else {
            (1.0, 1.0)
        };
        let raised = Drift {
            sd_mm: drift.sd_mm / keep.sqrt(),
            ..drift
        };
        let ou = Ou::new(raised, dt, rng);
        let start = ou.value;
        Smooth {
            ou,
            k,
            y: [start; 2],
        }
    }

    fn step(&mut self, rng: &mut Rng) -> f64 {
        let x = self.ou.step(rng) - self.ou.mean;
        self.y[0] += self.k * (x - self.y[0]);
        self.y[1] += self.k * (self.y[0] - self.y[1]);
        self.ou.mean + self.y[1]
    }
}

/// An Ornstein–Uhlenbeck process sampled at a fixed step, started from its stationary law.
struct Ou {
    mean: f64,
    sd: f64,
    decay: f64,
    value: f64,
}

impl Ou {
    fn new(drift: Drift, dt: f64, rng: &mut Rng) -> Ou {
        let decay = (-dt / drift.time_constant_s).exp();
        Ou {
            mean: drift.mean_mm,
            sd: drift.sd_mm,
            decay,
            value: rng.gauss(0.0, drift.sd_mm),
        }
    }

    fn step(&mut self, rng: &mut Rng) -> f64 {
        self.value = self.value * self.decay
            + self.sd * (1.0 - self.decay * self.decay).sqrt() * rng.normal();
        self.mean + self.value
    }
}

/// The demand factor of every frame of a piece.
pub fn demand_factors(
    model: &NoiseModel,
    difficulty: u8,
    onsets: &[f64],
    n_frames: usize,
    fps: FrameRate,
) -> Vec<f64> {
    let mut sorted = onsets.to_vec();
    sorted.sort_by(f64::total_cmp);
    (0..n_frames)
        .map(|i| {
            let t = fps.time_of(i as u32);
            let lo = sorted.partition_point(|&o| o < t - 1.0);
            let hi = sorted.partition_point(|&o| o < t + 1.0);
            let rate = (hi - lo) as f64 / 2.0;
            1.0 + model.demand.per_level * (difficulty as f64 - 2.0).max(0.0)
                + model.demand.per_note_per_s * rate
                + model.demand.per_minute * t / 60.0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_noise_files_name_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("noise.json");
        let mut bad: serde_json::Value = serde_json::from_str(FURELISE).unwrap();
        bad["jitter_mm"] = serde_json::json!(-1.0);
        std::fs::write(&path, bad.to_string()).unwrap();
        let message = NoiseModel::load(path.to_str().unwrap()).unwrap_err();
        assert!(
            message.contains("jitter_mm") && message.contains("noise.json"),
            "{message}"
        );
        std::fs::write(&path, r#"{"jitter": 1}"#).unwrap();
        let message = NoiseModel::load(path.to_str().unwrap()).unwrap_err();
        assert!(message.contains("line 1"), "{message}");
        assert_eq!(NoiseModel::load("none").unwrap(), None);
        // A time constant of zero would divide by zero in the drift's decay and variance.
        for (group, field) in [
            ("vertical", "time_constant_s"),
            ("horizontal", "time_constant_s"),
            ("finger", "time_constant_s"),
            ("time_offset", "time_constant_s"),
            ("failures", "duration_s"),
        ] {
            let mut bad: serde_json::Value = serde_json::from_str(FURELISE).unwrap();
            bad[group][field] = serde_json::json!(0.0);
            std::fs::write(&path, bad.to_string()).unwrap();
            let message = NoiseModel::load(path.to_str().unwrap()).unwrap_err();
            assert!(
                message.contains(&format!("`{group}.{field}`")) && message.contains("must be > 0"),
                "{message}"
            );
        }
    }

    /// Mean size of a joint's frame-to-frame step and of its second difference, millimetres.
    fn steps_mm(path: &[Vec3]) -> (f64, f64) {
        let n = path.len() as f64 - 2.0;
        let first = path
            .windows(2)
            .map(|w| (w[1] - w[0]).length() as f64)
            .sum::<f64>()
            / n;
        let second = path
            .windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]).length() as f64)
            .sum::<f64>()
            / n;
        (1000.0 * first, 1000.0 * second)
    }

    #[test]
    fn the_capture_error_drifts_rather_than_jumps() {
        let fps = FrameRate::FURELISE;
        let truth = vec![[Vec3::ZERO; Joint::COUNT]; 20000];
        let tip = |model: &NoiseModel| -> Vec<Vec3> {
            let captured = model.apply(&truth, &vec![1.0; truth.len()], fps, &mut Rng::new(5));
            captured
                .iter()
                .map(|f| f[Joint::tip(data_schema::Finger::Index).index()])
                .collect()
        };
        let smoothed = NoiseModel {
            failures: Failures::NONE,
            ..NoiseModel::furelise()
        };
        let raw = NoiseModel {
            smoothing_s: 0.0,
            jitter_mm: 1.0,
            ..smoothed
        };
        let (raw_step, raw_acc) = steps_mm(&tip(&raw));
        let (step, acc) = steps_mm(&tip(&smoothed));
        // White jitter of 1 mm alone makes a second difference of about 3.5 mm a frame; the
        // smoothed drifts of a few millimetres change by a few hundredths of a millimetre a
        // frame, and their steps are a fraction of the raw ones.
        assert!(
            raw_acc > 2.0,
            "raw: step {raw_step} mm, second difference {raw_acc} mm"
        );
        assert!(
            acc < 0.1 && acc * 30.0 < raw_acc,
            "smoothed: second difference {acc} mm"
        );
        assert!(
            step < 0.5 && step * 4.0 < raw_step,
            "steps {step} vs {raw_step} mm"
        );
    }

    #[test]
    fn tracking_failures_pull_a_finger_away_and_back() {
        let still = Drift {
            mean_mm: 0.0,
            sd_mm: 0.0,
            time_constant_s: 1.0,
        };
        let model = NoiseModel {
            jitter_mm: 0.0,
            vertical: still,
            horizontal: still,
            finger: still,
            failures: Failures {
                per_minute: 20.0,
                offset_mm: 12.0,
                duration_s: 0.25,
            },
            ..NoiseModel::furelise()
        };
        let fps = FrameRate::FURELISE;
        let truth = vec![[Vec3::ZERO; Joint::COUNT]; 36_000];
        let captured = model.apply(&truth, &vec![1.0; truth.len()], fps, &mut Rng::new(9));
        let off_mm =
            |f: &[Vec3; Joint::COUNT]| f.iter().map(|p| p.length()).fold(0.0f32, f32::max) * 1000.0;
        let offsets: Vec<f32> = captured.iter().map(off_mm).collect();
        // Ten minutes at 20 a minute, each a quarter of a second or so: about 200 of them,
        // never more than 1.5 × 12 mm, and most of the time the hand is where it is.
        let starts = offsets
            .windows(2)
            .filter(|w| w[0] < 0.01 && w[1] >= 0.01)
            .count();
        assert!((120..280).contains(&starts), "{starts} failures");
        assert!(offsets.iter().all(|&o| o <= 18.0 + 1e-3));
        assert!(offsets.iter().any(|&o| o > 12.0));
        let away = offsets.iter().filter(|&&o| o > 0.01).count() as f64 / offsets.len() as f64;
        assert!((0.03..0.2).contains(&away), "away {away}");
        // They swell and fade: no frame-to-frame jump larger than a smooth bump allows.
        let (_, acc) = steps_mm(
            &captured
                .iter()
                .map(|f| f[Joint::tip(data_schema::Finger::Ring).index()])
                .collect::<Vec<_>>(),
        );
        assert!(acc < 0.2, "{acc}");
    }

    #[test]
    fn displacements_have_the_configured_spread() {
        let model = NoiseModel {
            failures: Failures::NONE,
            ..NoiseModel::furelise()
        };
        let fps = FrameRate::FURELISE;
        let truth = vec![[Vec3::ZERO; Joint::COUNT]; 20000];
        let captured = model.apply(&truth, &vec![1.0; truth.len()], fps, &mut Rng::new(3));
        let z: Vec<f64> = captured.iter().map(|f| f[0].z as f64 * 1000.0).collect();
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        // The wrist carries the hand's vertical drift plus jitter, nothing of the fingers'.
        assert!((mean - model.vertical.mean_mm).abs() < 1.5, "mean {mean}");
        let sd = (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / z.len() as f64).sqrt();
        let expected = (model.vertical.sd_mm.powi(2) + model.jitter_mm.powi(2)).sqrt();
        assert!(
            (sd - expected).abs() < 0.4 * expected,
            "sd {sd} vs {expected}"
        );
    }
}
