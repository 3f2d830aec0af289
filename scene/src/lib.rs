//! A piece's hands and keys as something to look at. [`gltf`] writes them as one binary glTF
//! file (both hands' joints and bones animated at the motion's frame rate, the 88 keys going
//! down and up with the notes, a second motion beside the first) that Blender, three.js and
//! every glTF viewer open; [`view`] writes them as one self-contained web page that plays them
//! back (three.js, vendored).
//!
//! Everything is read in the piano frame of the dataset contract (metres, X front–back, Y
//! along the keyboard, Z up) and written in glTF's Y-up frame as the key meshes' OBJ files are:
//! glTF (x, y, z) = piano (x, z, −y), a rotation, so nothing is mirrored.
#![deny(missing_docs)]

mod glb;
pub mod gltf;
mod shapes;
pub mod view;

use data_schema::DataError;
use data_schema::PieceId;
use data_schema::dataset::Dataset;
use data_schema::tables::metadata::PieceMeta;
use glam::Vec3;

/// How far from the keyboard's origin a joint may be and still be drawn: 3.2 m, twice the
/// keyboard's length, and what the page's 0.1 mm steps in int16 reach. A position beyond it is
/// most likely a motion in millimetres where the contract says metres; both pictures count
/// such positions, and the command line warns.
pub const FAR_M: f32 = 3.2;

/// Whether `p` is a position, but beyond [`FAR_M`] on some axis.
pub(crate) fn is_far(p: Vec3) -> bool {
    p.is_finite() && p.abs().max_element() > FAR_M
}

/// The metadata of `piece`, or an error naming it.
pub(crate) fn piece_meta(dataset: &Dataset, piece: &PieceId) -> Result<PieceMeta, DataError> {
    find_piece(dataset, &dataset.pieces(None)?, piece).cloned()
}

/// `piece` among `pieces` (the dataset's), or an error naming it.
pub(crate) fn find_piece<'p>(
    dataset: &Dataset,
    pieces: &'p [PieceMeta],
    piece: &PieceId,
) -> Result<&'p PieceMeta, DataError> {
    pieces.iter().find(|p| &p.piece_id == piece).ok_or_else(|| {
        DataError::invalid(dataset.metadata_path(), format!("no piece {piece}"))
            .in_field("piece_id")
    })
}

/// Refuses a picture of other than one or two motions (the second stands beside the first),
/// naming the file it would have written.
pub(crate) fn one_or_two(
    motions: &[data_schema::dataset::MotionSource],
    out: &std::path::Path,
) -> Result<(), DataError> {
    if motions.is_empty() || motions.len() > 2 {
        return Err(DataError::invalid(
            out,
            format!("give one or two motions to show, not {}", motions.len()),
        ));
    }
    Ok(())
}

/// A point of the piano frame in glTF's Y-up frame.
pub(crate) fn y_up(p: Vec3) -> [f32; 3] {
    [p.x, p.z, -p.y]
}
