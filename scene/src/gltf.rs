//! `tipiano export gltf`: one piece as a binary glTF file.
//!
//! - Each motion's hands: per hand a root node with a node per joint (MANO names, `left_wrist`
//!   …), their translations animated frame by frame (linear), and one skinned mesh of joint
//!   cubes and bone boxes that follows them ([`crate::shapes`]). Joints a motion does not have
//!   (Stages 1–3 have the wrist and tips only) are left out, and bones with them.
//! - The keys: the dataset's key meshes (else the standard keyboard's), each a node that goes
//!   down by its key's travel while a note sounds on it (step interpolation).
//! - A second motion stands beside the first, behind it along the piano's X axis
//!   ([`BESIDE_M`]), with a keyboard of its own playing the same notes.
//!
//! A frame where a joint's position is not finite (an occluded marker) holds the joint where
//! it last was (or first is): glTF has no "missing", and a NaN would make the file invalid.
//! How many such joint-frames were bridged is in the summary.

use crate::glb;
use crate::shapes;
use crate::y_up;
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::keyboard::Keyboard;
use data_schema::mesh::PianoMesh;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::Motion;
use data_schema::tables::notes;
use data_schema::{DataError, Hand, Joint, Key};
use glam::Vec3;
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How far a second motion stands behind the first, metres along the piano's X axis: clear of
/// the first keyboard (15 cm deep) and of hands reaching in over it.
pub const BESIDE_M: f32 = 0.5;

/// Colours of each motion's left and right hand (linear RGBA): the first motion's blue and
/// orange, the second's green and magenta.
const HAND_COLOURS: [[[f32; 4]; 2]; 2] = [
    [[0.10, 0.35, 0.85, 1.0], [0.90, 0.45, 0.10, 1.0]],
    [[0.15, 0.65, 0.25, 1.0], [0.75, 0.15, 0.60, 1.0]],
];
const WHITE_KEY: [f32; 4] = [0.92, 0.92, 0.88, 1.0];
const BLACK_KEY: [f32; 4] = [0.05, 0.05, 0.05, 1.0];

/// What an export wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct GltfSummary {
    /// The file.
    pub out: PathBuf,
    /// The piece.
    pub piece: String,
    /// Each motion shown, in order (the first in front).
    pub motions: Vec<String>,
    /// Frames of each motion.
    pub frames: Vec<usize>,
    /// Joints animated, over all motions and hands.
    pub joints: usize,
    /// Joint-frames whose position was not finite, held at the joint's nearest finite one.
    pub bridged_joint_frames: usize,
    /// Joint positions beyond [`crate::FAR_M`] of the keyboard's origin: a motion in
    /// millimetres, most likely (drawn where they are, far off).
    pub far_positions: usize,
    /// Notes that move a key.
    pub notes: usize,
    /// Animation length, seconds.
    pub duration_s: f64,
    /// Bytes written.
    pub bytes: usize,
}

/// Writes `piece` of `dataset` with each of `motions` (one or two) to `out` as a `.glb` file,
/// atomically.
pub fn export(
    dataset: &Dataset,
    piece: &PieceId,
    motions: &[MotionSource],
    out: &Path,
) -> Result<GltfSummary, DataError> {
    crate::one_or_two(motions, out)?;
    let meta = crate::piece_meta(dataset, piece)?;
    let shown: Vec<(String, Motion)> = motions
        .iter()
        .map(|source| Ok((source.label(), dataset.read_whole_motion(source, &meta)?)))
        .collect::<Result<_, DataError>>()?;
    let piano = dataset.piano()?;
    let keyboard = piano.keyboard();
    let presses = presses(dataset, &meta)?;
    let fps = dataset.info().fps;
    let frame_s = f64::from(fps.den) / f64::from(fps.num);

    let mut scene = Builder::default();
    let mut summary = GltfSummary {
        out: out.to_path_buf(),
        piece: piece.to_string(),
        motions: Vec::new(),
        frames: Vec::new(),
        joints: 0,
        bridged_joint_frames: 0,
        far_positions: 0,
        notes: presses.values().map(Vec::len).sum(),
        duration_s: meta.duration_s,
        bytes: 0,
    };
    let mut roots = Vec::new();
    for (k, (label, motion)) in shown.iter().enumerate() {
        let offset = Vec3::new(BESIDE_M * k as f32, 0.0, 0.0);
        let times = scene.times(motion.n_frames(), frame_s);
        for hand in Hand::BOTH {
            let colour = HAND_COLOURS[k][usize::from(hand == Hand::Right)];
            let placed = scene.hand(label, motion, hand, offset, times, colour);
            summary.joints += placed.joints;
            summary.bridged_joint_frames += placed.bridged;
            roots.extend(placed.roots);
        }
        roots.push(scene.keyboard(label, &piano, &keyboard, &presses, offset));
        summary.motions.push(label.clone());
        summary.frames.push(motion.n_frames());
        summary.far_positions += Hand::BOTH
            .iter()
            .flat_map(|&hand| (0..motion.n_frames()).flat_map(move |t| motion.frame(hand, t)))
            .filter(|p| crate::is_far(**p))
            .count();
    }
    let bytes = scene.finish(roots, piece)?;
    summary.bytes = bytes.len();
    data_schema::durable::atomic::write_bytes_atomic(out, &bytes)?;
    Ok(summary)
}

/// Each key's sounding intervals, seconds, merged where one note ends as the next begins.
fn presses(
    dataset: &Dataset,
    meta: &PieceMeta,
) -> Result<BTreeMap<Key, Vec<(f64, f64)>>, DataError> {
    let mut by_key: BTreeMap<Key, Vec<(f64, f64)>> = BTreeMap::new();
    for n in notes::read(&dataset.notes_path())?
        .into_iter()
        .filter(|n| n.piece_id == meta.piece_id)
    {
        by_key
            .entry(n.key)
            .or_default()
            .push((n.onset_s, n.offset_s));
    }
    for spans in by_key.values_mut() {
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f64, f64)> = Vec::with_capacity(spans.len());
        for &(on, off) in spans.iter() {
            match merged.last_mut() {
                Some(last) if on <= last.1 => last.1 = last.1.max(off),
                _ => merged.push((on, off)),
            }
        }
        *spans = merged;
    }
    Ok(by_key)
}

/// One hand placed in the scene.
struct PlacedHand {
    roots: Vec<json::Index<json::Node>>,
    joints: usize,
    bridged: usize,
}

/// The glTF document and its binary buffer, growing together.
#[derive(Default)]
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
    channels: Vec<json::animation::Channel>,
    samplers: Vec<json::animation::Sampler>,
    /// The time accessor of each frame count already written.
    times: BTreeMap<usize, json::Index<json::Accessor>>,
}

impl Builder {
    /// `bytes` as a buffer view, 4-byte aligned.
    fn view(
        &mut self,
        bytes: &[u8],
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        self.bin.resize(self.bin.len().div_ceil(4) * 4, 0);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64(bytes.len() as u64),
            byte_offset: Some(USize64(offset as u64)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        })
    }

    /// An accessor of `count` elements of `type_` over a new view of `bytes`.
    fn accessor(
        &mut self,
        bytes: &[u8],
        count: usize,
        component: json::accessor::ComponentType,
        type_: json::accessor::Type,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let view = self.view(bytes, target);
        let (min, max) = match bounds {
            Some((min, max)) => (Some(min.into()), Some(max.into())),
            None => (None, None),
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64(count as u64),
            component_type: Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// 3-vectors as a float accessor; with their bounds where glTF requires them.
    fn vec3s(
        &mut self,
        values: &[[f32; 3]],
        bounded: bool,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let bounds = bounded.then(|| bounds(values));
        let bytes: Vec<u8> = values
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        self.accessor(
            &bytes,
            values.len(),
            json::accessor::ComponentType::F32,
            json::accessor::Type::Vec3,
            bounds,
            target,
        )
    }

    /// Scalar times, seconds, with their bounds (a sampler's input needs them).
    fn scalars(&mut self, times: &[f32]) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = times.iter().flat_map(|v| v.to_le_bytes()).collect();
        let (lo, hi) = (times[0], times[times.len() - 1]);
        self.accessor(
            &bytes,
            times.len(),
            json::accessor::ComponentType::F32,
            json::accessor::Type::Scalar,
            Some((vec![lo], vec![hi])),
            None,
        )
    }

    /// The times of `frames` frames `frame_s` apart, written once per frame count.
    fn times(&mut self, frames: usize, frame_s: f64) -> json::Index<json::Accessor> {
        if let Some(&t) = self.times.get(&frames) {
            return t;
        }
        let times: Vec<f32> = (0..frames.max(1))
            .map(|i| (i as f64 * frame_s) as f32)
            .collect();
        let t = self.scalars(&times);
        self.times.insert(frames, t);
        t
    }

    /// Animates `node`'s translation with `values` at `times`.
    fn animate(
        &mut self,
        node: json::Index<json::Node>,
        times: json::Index<json::Accessor>,
        values: &[[f32; 3]],
        interpolation: json::animation::Interpolation,
    ) {
        let output = self.vec3s(values, false, None);
        let sampler = json::Index::new(self.samplers.len() as u32);
        self.samplers.push(json::animation::Sampler {
            input: times,
            interpolation: Valid(interpolation),
            output,
            extensions: None,
            extras: Default::default(),
        });
        self.channels.push(json::animation::Channel {
            sampler,
            target: json::animation::Target {
                node,
                path: Valid(json::animation::Property::Translation),
                extensions: None,
                extras: Default::default(),
            },
            extensions: None,
            extras: Default::default(),
        });
    }

    fn material(&mut self, name: &str, colour: [f32; 4]) -> json::Index<json::Material> {
        self.root.push(json::Material {
            name: Some(name.into()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor(colour),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.8),
                ..Default::default()
            },
            ..Default::default()
        })
    }

    /// One hand of `motion`: its joint nodes under a root, animated, and the skinned mesh.
    fn hand(
        &mut self,
        label: &str,
        motion: &Motion,
        hand: Hand,
        offset: Vec3,
        times: json::Index<json::Accessor>,
        colour: [f32; 4],
    ) -> PlacedHand {
        let side = match hand {
            Hand::Left => "left",
            Hand::Right => "right",
        };
        let mut bridged = 0;
        let mut slots: Vec<(Joint, json::Index<json::Node>)> = Vec::new();
        for &joint in motion.joints() {
            let Some((track, held)) = track(motion, hand, joint, offset) else {
                continue;
            };
            bridged += held;
            let node = self.root.push(json::Node {
                name: Some(format!("{side}_{}", joint.name())),
                translation: Some(track[0]),
                ..Default::default()
            });
            self.animate(node, times, &track, json::animation::Interpolation::Linear);
            slots.push((joint, node));
        }
        if slots.is_empty() {
            return PlacedHand {
                roots: Vec::new(),
                joints: 0,
                bridged,
            };
        }
        let slot_of = |j: Joint| slots.iter().position(|(s, _)| *s == j);
        let bones: Vec<(usize, usize)> = slots
            .iter()
            .enumerate()
            .filter_map(|(c, (joint, _))| Some((slot_of(joint.parent()?)?, c)))
            .collect();
        let skeleton = self.root.push(json::Node {
            name: Some(format!("{label}: {side} hand")),
            children: Some(slots.iter().map(|(_, n)| *n).collect()),
            ..Default::default()
        });
        let skin = self.root.push(json::Skin {
            inverse_bind_matrices: None,
            joints: slots.iter().map(|(_, n)| *n).collect(),
            name: Some(format!("{label}: {side} hand")),
            skeleton: Some(skeleton),
            extensions: None,
            extras: Default::default(),
        });
        let shape = shapes::hand(slots.len(), &bones);
        let material = self.material(&format!("{label}: {side} hand"), colour);
        let mesh = self.skinned_mesh(&shape, material, &format!("{label}: {side} hand"));
        let body = self.root.push(json::Node {
            name: Some(format!("{label}: {side} hand mesh")),
            mesh: Some(mesh),
            skin: Some(skin),
            ..Default::default()
        });
        PlacedHand {
            roots: vec![skeleton, body],
            joints: slots.len(),
            bridged,
        }
    }

    fn skinned_mesh(
        &mut self,
        shape: &shapes::HandMesh,
        material: json::Index<json::Material>,
        name: &str,
    ) -> json::Index<json::Mesh> {
        use json::accessor::{ComponentType, Type};
        use json::buffer::Target::{ArrayBuffer, ElementArrayBuffer};
        let position = self.vec3s(&shape.positions, true, Some(ArrayBuffer));
        let n = shape.positions.len();
        let joints: Vec<u8> = shape.joints.iter().flatten().copied().collect();
        let joints = self.accessor(
            &joints,
            n,
            ComponentType::U8,
            Type::Vec4,
            None,
            Some(ArrayBuffer),
        );
        let weights: Vec<u8> = shape
            .weights
            .iter()
            .flatten()
            .flat_map(|w| w.to_le_bytes())
            .collect();
        let weights = self.accessor(
            &weights,
            n,
            ComponentType::F32,
            Type::Vec4,
            None,
            Some(ArrayBuffer),
        );
        let indices: Vec<u8> = shape.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let indices = self.accessor(
            &indices,
            shape.indices.len(),
            ComponentType::U16,
            Type::Scalar,
            None,
            Some(ElementArrayBuffer),
        );
        let attributes = BTreeMap::from([
            (Valid(json::mesh::Semantic::Positions), position),
            (Valid(json::mesh::Semantic::Joints(0)), joints),
            (Valid(json::mesh::Semantic::Weights(0)), weights),
        ]);
        self.mesh(attributes, indices, material, name)
    }

    fn mesh(
        &mut self,
        attributes: BTreeMap<
            json::validation::Checked<json::mesh::Semantic>,
            json::Index<json::Accessor>,
        >,
        indices: json::Index<json::Accessor>,
        material: json::Index<json::Material>,
        name: &str,
    ) -> json::Index<json::Mesh> {
        self.root.push(json::Mesh {
            name: Some(name.into()),
            primitives: vec![json::mesh::Primitive {
                attributes,
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
                extensions: None,
                extras: Default::default(),
            }],
            weights: None,
            extensions: None,
            extras: Default::default(),
        })
    }

    /// The 88 keys under one node, each going down by its travel while its notes sound.
    fn keyboard(
        &mut self,
        label: &str,
        piano: &PianoMesh,
        keyboard: &Keyboard,
        presses: &BTreeMap<Key, Vec<(f64, f64)>>,
        offset: Vec3,
    ) -> json::Index<json::Node> {
        use json::accessor::{ComponentType, Type};
        use json::buffer::Target::{ArrayBuffer, ElementArrayBuffer};
        let white = self.material("white key", WHITE_KEY);
        let black = self.material("black key", BLACK_KEY);
        let mut keys = Vec::new();
        for (mesh, shape) in piano.keys().iter().zip(keyboard.keys()) {
            let key = mesh.key;
            let positions: Vec<[f32; 3]> = mesh.vertices.iter().map(|&v| y_up(v)).collect();
            let position = self.vec3s(&positions, true, Some(ArrayBuffer));
            let indices: Vec<u8> = mesh
                .triangles
                .iter()
                .flatten()
                .flat_map(|i| i.to_le_bytes())
                .collect();
            let indices = self.accessor(
                &indices,
                mesh.triangles.len() * 3,
                ComponentType::U32,
                Type::Scalar,
                None,
                Some(ElementArrayBuffer),
            );
            let material = if key.is_black() { black } else { white };
            let attributes = BTreeMap::from([(Valid(json::mesh::Semantic::Positions), position)]);
            let mesh = self.mesh(attributes, indices, material, &key.name());
            let up = y_up(offset);
            let node = self.root.push(json::Node {
                name: Some(format!("{label}: key {}", key.name())),
                mesh: Some(mesh),
                translation: Some(up),
                ..Default::default()
            });
            if let Some(spans) = presses.get(&key) {
                let down = y_up(offset - Vec3::new(0.0, 0.0, shape.travel));
                let mut times = vec![0.0f32];
                let mut values = vec![up];
                for &(on, off) in spans {
                    // A note from the first instant replaces the key's resting start.
                    if on as f32 <= *times.last().expect("one at least") {
                        values.pop();
                        times.pop();
                    }
                    // Strictly increasing times, however near the two ends lie in f32.
                    let (on, off) = (on as f32, off as f32);
                    times.extend([on, off.max(on.next_up())]);
                    values.extend([down, up]);
                }
                let times = self.scalars(&times);
                self.animate(node, times, &values, json::animation::Interpolation::Step);
            }
            keys.push(node);
        }
        self.root.push(json::Node {
            name: Some(format!("{label}: keyboard")),
            children: Some(keys),
            ..Default::default()
        })
    }

    /// The finished document around the buffer, as GLB bytes.
    fn finish(
        mut self,
        roots: Vec<json::Index<json::Node>>,
        piece: &PieceId,
    ) -> Result<Vec<u8>, DataError> {
        self.bin.resize(self.bin.len().div_ceil(4) * 4, 0);
        self.root.push(json::Buffer {
            byte_length: USize64(self.bin.len() as u64),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        if !self.channels.is_empty() {
            self.root.push(json::Animation {
                name: Some(piece.to_string()),
                channels: std::mem::take(&mut self.channels),
                samplers: std::mem::take(&mut self.samplers),
                extensions: None,
                extras: Default::default(),
            });
        }
        let scene = self.root.push(json::Scene {
            name: Some(piece.to_string()),
            nodes: roots,
            extensions: None,
            extras: Default::default(),
        });
        self.root.scene = Some(scene);
        self.root.asset = json::Asset {
            generator: Some(format!("tipiano {}", env!("CARGO_PKG_VERSION"))),
            version: "2.0".into(),
            ..Default::default()
        };
        let text = self
            .root
            .to_vec()
            .map_err(|e| DataError::invalid(Path::new(piece.as_str()), e.to_string()))?;
        Ok(glb::container(&text, &self.bin))
    }
}

/// `joint`'s track in glTF coordinates, its non-finite frames held at the nearest finite one,
/// and how many were; `None` where no frame is finite.
fn track(
    motion: &Motion,
    hand: Hand,
    joint: Joint,
    offset: Vec3,
) -> Option<(Vec<[f32; 3]>, usize)> {
    let positions: Vec<Option<Vec3>> = (0..motion.n_frames())
        .map(|t| motion.position(hand, t, joint).filter(|p| p.is_finite()))
        .collect();
    let first = positions.iter().flatten().next().copied()?;
    let mut last = first;
    let mut held = 0;
    let track = positions
        .iter()
        .map(|p| {
            match p {
                Some(p) => last = *p,
                None => held += 1,
            }
            y_up(last + offset)
        })
        .collect();
    Some((track, held))
}

/// Per-component bounds of `values`.
fn bounds(values: &[[f32; 3]]) -> (Vec<f32>, Vec<f32>) {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for v in values {
        for i in 0..3 {
            min[i] = min[i].min(v[i]);
            max[i] = max[i].max(v[i]);
        }
    }
    (min.to_vec(), max.to_vec())
}
