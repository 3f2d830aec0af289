//! Capture noise: what markerless motion capture does to true hand motion.
//!
//! The paper names four effects of FürElise's capture: per-frame jitter, vertical displacement
//! (fingertips hovering above the keys they press), horizontal displacement (tips between keys),
//! and temporal misalignment between motion and MIDI; all worse in long and demanding passages.
//! Each effect here is a parameter of a [`NoiseModel`], read from a JSON file whose fields
//! `corpus/README.md` documents; `presets/furelise.json` is calibrated with `metrics f1`.
//!
//! Displacements are slow (Ornstein–Uhlenbeck processes with a time constant) and move the
//! whole hand rigidly, plus a smaller per-finger part that grows from knuckle to tip, so that
//! captured hands keep their shape as a fitted hand model would; jitter is white. A demand
//! factor scales all of them by difficulty, by the local note rate and by time into the piece.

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

/// Parameters of the capture noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseModel {
    /// White noise per joint and axis, standard deviation, millimetres.
    pub jitter_mm: f64,
    /// Vertical displacement of the whole hand.
    pub vertical: Drift,
    /// Horizontal displacement of the whole hand (along the keyboard; half as much front–back).
    pub horizontal: Drift,
    /// Displacement of each finger on its own, all axes, full at the tip.
    pub finger: Drift,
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
            ("vertical", self.vertical.time_constant_s),
            ("horizontal", self.horizontal.time_constant_s),
            ("finger", self.finger.time_constant_s),
            ("time_offset", self.time_offset.time_constant_s),
        ] {
            if !(tc.is_finite() && tc > 0.0) {
                return Err(format!("field `{name}.time_constant_s`: {tc} must be > 0"));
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
        let mut vertical = Ou::new(self.vertical, dt, rng);
        let mut horizontal = [
            Ou::new(self.horizontal, dt, rng),
            Ou::new(self.horizontal, dt, rng),
        ];
        let mut fingers: Vec<[Ou; 3]> = (0..5)
            .map(|_| {
                [
                    Ou::new(self.finger, dt, rng),
                    Ou::new(self.finger, dt, rng),
                    Ou::new(self.finger, dt, rng),
                ]
            })
            .collect();
        // The time offset is an OU process too, in milliseconds.
        let time = self.time_offset;
        let mut shift = Ou::new(
            Drift {
                mean_mm: 0.0,
                sd_mm: time.sd_ms,
                time_constant_s: time.time_constant_s,
            },
            dt,
            rng,
        );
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
                    * k;
                let mut frame = [Vec3::ZERO; Joint::COUNT];
                let finger_offsets: Vec<Vec3> = fingers
                    .iter_mut()
                    .map(|f| {
                        Vec3::new(
                            f[0].step(rng) as f32,
                            f[1].step(rng) as f32,
                            f[2].step(rng) as f32,
                        ) * mm
                            * k
                    })
                    .collect();
                for j in Joint::all() {
                    let p = truth[lo][j.index()].lerp(truth[hi][j.index()], frac);
                    let own = j.part().map_or(Vec3::ZERO, |(finger, segment)| {
                        finger_offsets[finger.number() as usize - 1]
                            * ((segment as usize + 1) as f32 / 4.0)
                    });
                    let jitter = Vec3::new(
                        rng.normal() as f32,
                        rng.normal() as f32,
                        rng.normal() as f32,
                    ) * (self.jitter_mm * mm as f64) as f32
                        * k;
                    frame[j.index()] = p + hand + own + jitter;
                }
                frame
            })
            .collect()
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
    }

    #[test]
    fn displacements_have_the_configured_spread() {
        let model = NoiseModel::furelise();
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
