//! The simulated performance corpus, Tipiano's embedded default dataset. Real data comes in
//! through the `import` crate; this crate only simulates (it reads real MIDI through `import`
//! when asked to perform it).
//!
//! A simulated piece goes through the same stages a real recording has behind it: music is
//! composed from textures real repertoire uses ([`music`]), fingered by a planner that
//! minimises biomechanical cost (`fingering::planner`), played by a pianist with published hand
//! dimensions ([`anthropometry`], [`performer`]), and captured with the errors markerless
//! capture makes ([`noise`]). Unlike real capture it keeps the true motion, fingering and
//! gestures ([`gestures`]) beside the captured motion, so every later stage can be scored.
//! Everything random draws from seeded streams ([`rng`]): the same seed gives the same bytes.
#![deny(missing_docs)]

pub mod anthropometry;
pub mod generate;
pub mod gestures;
pub mod midi_out;
pub mod music;
pub mod noise;
pub mod performer;
pub mod rng;
