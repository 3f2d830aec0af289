//! A piece's hands and keys as something to look at. [`gltf`] writes them as one binary glTF
//! file (both hands' joints and bones animated at the motion's frame rate, the 88 keys going
//! down and up with the notes, a second motion beside the first) that Blender, three.js and
//! every glTF viewer open.
//!
//! Everything is read in the piano frame of the dataset contract (metres, X front–back, Y
//! along the keyboard, Z up) and written in glTF's Y-up frame as the key meshes' OBJ files are:
//! glTF (x, y, z) = piano (x, z, −y), a rotation, so nothing is mirrored.
#![deny(missing_docs)]

mod glb;
pub mod gltf;
mod shapes;

use glam::Vec3;

/// A point of the piano frame in glTF's Y-up frame.
pub(crate) fn y_up(p: Vec3) -> [f32; 3] {
    [p.x, p.z, -p.y]
}
