//! Key meshes: triangle meshes of the 88 keys, written and read as FürElise-style
//! `piano_meshes/0.obj … 87.obj`.
//!
//! Files are **Y-up**, as FürElise's are: a file vertex `[x, y, z]` is the piano-frame point
//! `[x, −z, y]`. We write our own meshes in the same convention, so that one reader loads both
//! and every later command can run against a real piano's meshes. Ours are closed (every edge
//! shared by two triangles, [`KeyMesh::unmatched_edges`]); a real piano's need not be:
//! Blender's exports have n-gons and T-junctions ([`obj`]), and what key contact needs of a
//! mesh — its top's outline, rest height and extent — is judged where it matters ([`top`]).

mod obj;
pub mod top;

pub use obj::WELD;

use crate::DataError;
use crate::durable::atomic::write_atomic;
use crate::key::Key;
use crate::keyboard::{KeyShape, Keyboard, Outline, standard_travel};
use glam::{Vec2, Vec3};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A closed triangle mesh of one key, in the piano frame.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyMesh {
    /// Which key.
    pub key: Key,
    /// Vertex positions in metres.
    pub vertices: Vec<Vec3>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl KeyMesh {
    /// The closed mesh of `shape`: its outline triangulated (constrained Delaunay) at
    /// `top_z`, the same triangles reversed at `bottom_z`, and a wall along every edge.
    pub fn extrude(shape: &KeyShape) -> KeyMesh {
        let outline = shape.outline.points();
        let top = triangulate_outline(&shape.outline);
        let n = outline.len() as u32;
        let mut vertices: Vec<Vec3> = outline.iter().map(|p| p.extend(shape.top_z)).collect();
        vertices.extend(outline.iter().map(|p| p.extend(shape.bottom_z)));
        let mut triangles = top.clone();
        triangles.extend(top.iter().map(|&[a, b, c]| [a + n, c + n, b + n]));
        for a in 0..n {
            let b = (a + 1) % n;
            triangles.push([a, a + n, b + n]);
            triangles.push([a, b + n, b]);
        }
        KeyMesh {
            key: shape.key,
            vertices,
            triangles,
        }
    }

    /// Edges that do not have exactly one partner running the other way. An empty answer means
    /// the mesh is closed (every edge shared by two triangles) and consistently oriented.
    pub fn unmatched_edges(&self) -> Vec<[u32; 2]> {
        let mut count: HashMap<[u32; 2], i32> = HashMap::new();
        for &[a, b, c] in &self.triangles {
            for (from, to) in [(a, b), (b, c), (c, a)] {
                *count.entry([from, to]).or_default() += 1;
            }
        }
        let mut bad: Vec<[u32; 2]> = count
            .iter()
            .filter(|&(&[from, to], &n)| n != 1 || count.get(&[to, from]) != Some(&1))
            .map(|(&edge, _)| edge)
            .collect();
        bad.sort_unstable();
        bad
    }

    /// The key's shape as the mesh shows it: the outline of its top surface, that surface's
    /// highest point and the mesh's lowest ([`top`] says how the top is found, and when a mesh
    /// has none that can be trusted).
    pub fn shape(&self) -> Result<KeyShape, top::TopError> {
        let (outline, top_z) = top::top(&self.vertices, &self.triangles)?;
        let bottom_z = self
            .vertices
            .iter()
            .map(|v| v.z)
            .fold(f32::INFINITY, f32::min);
        Ok(KeyShape {
            key: self.key,
            outline,
            top_z,
            bottom_z,
            travel: standard_travel(self.key),
        })
    }

    /// The mesh as Wavefront OBJ text, Y-up (see the module docs), in metres.
    pub fn to_obj(&self) -> String {
        let mut text = format!(
            "# Tipiano key mesh: key {} ({}, MIDI {}, {})\n# Y-up like FürElise piano_meshes: file (x, y, z) = piano (x, z, -y), metres\no key_{}\n",
            self.key.index(),
            self.key,
            self.key.midi(),
            if self.key.is_black() {
                "black"
            } else {
                "white"
            },
            self.key.index()
        );
        for v in &self.vertices {
            let [x, y, z] = to_y_up(*v).to_array().map(clean_zero);
            text.push_str(&format!("v {x:.7} {y:.7} {z:.7}\n"));
        }
        for t in &self.triangles {
            text.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        text
    }

    /// Parses Y-up OBJ text, ours or Blender's ([`obj`]); `path` only names the file in errors.
    pub fn from_obj(key: Key, text: &str, path: &Path) -> Result<KeyMesh, DataError> {
        obj::read(key, text, path)
    }
}

/// The 88 key meshes of a piano, with the shape of each.
#[derive(Clone, Debug, PartialEq)]
pub struct PianoMesh {
    keys: Vec<KeyMesh>,
    /// Each mesh's [`KeyMesh::shape`], found when the meshes were made or read.
    shapes: Vec<KeyShape>,
    /// How far the meshes were moved up on loading to put the white key tops at `z = 0` (see
    /// [`PianoMesh::read_dir`]). Motion captured over that piano needs the same shift.
    pub z_shift: f32,
}

/// The largest key mesh read: 64 MiB of OBJ text (a FürElise key is about 10 KiB).
pub const OBJ_CAP: crate::input::Cap = crate::input::Cap::mib(64, "a key mesh (OBJ)");

impl PianoMesh {
    /// The meshes of the standard keyboard.
    pub fn standard() -> PianoMesh {
        let keys: Vec<KeyMesh> = Keyboard::standard()
            .keys()
            .iter()
            .map(KeyMesh::extrude)
            .collect();
        let shapes = keys
            .iter()
            .map(|m| m.shape().expect("a standard key has a closed flat top"))
            .collect();
        PianoMesh {
            keys,
            shapes,
            z_shift: 0.0,
        }
    }

    /// The mesh of `key`.
    pub fn key(&self, key: Key) -> &KeyMesh {
        &self.keys[key.index()]
    }

    /// All 88 meshes, low to high.
    pub fn keys(&self) -> &[KeyMesh] {
        &self.keys
    }

    /// Path of `key`'s mesh inside a mesh folder.
    pub fn file_name(key: Key) -> String {
        format!("{}.obj", key.index())
    }

    /// Writes `0.obj … 87.obj` into `dir`, each atomically. Returns the paths written.
    pub fn write_dir(&self, dir: &Path) -> Result<Vec<PathBuf>, DataError> {
        self.keys
            .iter()
            .map(|mesh| {
                let path = dir.join(PianoMesh::file_name(mesh.key));
                write_atomic(&path, |w| w.write_all(mesh.to_obj().as_bytes()))?;
                Ok(path)
            })
            .collect()
    }

    /// Reads a mesh folder — ours or FürElise's `piano_meshes/` as Blender wrote them —
    /// rotating Y-up to the piano frame, then moving everything up or down so that the white key
    /// tops (their median) lie at `z = 0` as the convention says; the move is kept in
    /// [`PianoMesh::z_shift`]. The one validation of a mesh folder, for `dataset check` and
    /// every command that judges key contact alike, refusing with the file and the reason what
    /// key contact cannot use: a coordinate that is not finite, a mesh of no extent, no top that
    /// can be trusted ([`top`]: no face looking up, or a top open along an edge), and meshes out
    /// of key order along the keyboard (a file holding another key's mesh would silently move
    /// that key). A mesh need not be closed (see the module's doc).
    pub fn read_dir(dir: &Path) -> Result<PianoMesh, DataError> {
        if !dir.is_dir() {
            return Err(DataError::invalid(
                dir,
                "not a folder of key meshes (0.obj … 87.obj)",
            ));
        }
        let mut keys = Vec::with_capacity(Key::COUNT);
        for key in Key::all() {
            let path = dir.join(PianoMesh::file_name(key));
            let text = crate::input::read_to_string(&path, OBJ_CAP)?;
            let mesh = KeyMesh::from_obj(key, &text, &path)?;
            let (low, high) = mesh
                .vertices
                .iter()
                .fold((Vec3::MAX, Vec3::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
            if (high - low).truncate().min_element() < MIN_EXTENT {
                return Err(DataError::invalid(
                    &path,
                    format!(
                        "the mesh of {} spans {:.2} × {:.2} mm seen from above: no key is that small",
                        key.name(),
                        (high.x - low.x) * 1000.0,
                        (high.y - low.y) * 1000.0
                    ),
                ));
            }
            keys.push(mesh);
        }
        check_key_order(&keys, dir)?;
        let mut white_tops: Vec<f32> = keys
            .iter()
            .filter(|m| !m.key.is_black())
            .map(|m| m.vertices.iter().map(|v| v.z).fold(f32::MIN, f32::max))
            .collect();
        white_tops.sort_by(f32::total_cmp);
        let z_shift = -white_tops[white_tops.len() / 2];
        for mesh in &mut keys {
            for v in &mut mesh.vertices {
                v.z += z_shift;
            }
        }
        let shapes = keys
            .iter()
            .map(|mesh| {
                mesh.shape().map_err(|e| {
                    DataError::invalid(
                        dir.join(PianoMesh::file_name(mesh.key)),
                        format!("the mesh of {}: {e}", mesh.key.name()),
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(PianoMesh {
            keys,
            shapes,
            z_shift,
        })
    }

    /// The keyboard these meshes describe: each key's top outline, rest height and extent.
    /// Travel is not part of a mesh; it takes the standard value of the key's colour.
    pub fn keyboard(&self) -> Keyboard {
        Keyboard::from_shapes(self.shapes.clone()).expect("one shape per key, in key order")
    }
}

/// A key mesh narrower than this seen from above, along X or Y, is no key: 1 mm (the narrowest
/// key top is about 10 mm wide).
const MIN_EXTENT: f32 = 0.001;

/// Each mesh's middle along the keyboard (the centre of its extent in y) must lie beyond the
/// previous key's: white and black keys alternate with their middles in pitch order, so a mesh
/// in another key's file breaks the order.
fn check_key_order(keys: &[KeyMesh], dir: &Path) -> Result<(), DataError> {
    let middle = |m: &KeyMesh| {
        let (low, high) = m
            .vertices
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), v| (l.min(v.y), h.max(v.y)));
        (low + high) / 2.0
    };
    for pair in keys.windows(2) {
        let (a, b) = (middle(&pair[0]), middle(&pair[1]));
        if b <= a {
            return Err(DataError::invalid(
                dir.join(PianoMesh::file_name(pair[1].key)),
                format!(
                    "the mesh in this file, meant for {}, lies at y = {:.1} mm, not beyond {}'s \
                     ({} at {:.1} mm): the files are not in key order (0.obj is A0, 87.obj C8)",
                    pair[1].key.name(),
                    b * 1000.0,
                    pair[0].key.name(),
                    PianoMesh::file_name(pair[0].key),
                    a * 1000.0
                ),
            ));
        }
    }
    Ok(())
}

/// Triangles (indices into the outline's points) covering the outline, counter-clockwise.
fn triangulate_outline(outline: &Outline) -> Vec<[u32; 3]> {
    let points = outline.points();
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
    let mut index_of = HashMap::new();
    let handles: Vec<_> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let handle = cdt
                .insert(Point2::new(f64::from(p.x), f64::from(p.y)))
                .expect("finite outline point");
            index_of.insert(handle.index(), i as u32);
            handle
        })
        .collect();
    for (i, &from) in handles.iter().enumerate() {
        cdt.add_constraint(from, handles[(i + 1) % handles.len()]);
    }
    // spade triangulates the convex hull; keep the faces inside the (possibly notched) outline.
    cdt.inner_faces()
        .filter(|face| {
            let [a, b, c] = face.positions();
            let centroid = Vec2::new(
                ((a.x + b.x + c.x) / 3.0) as f32,
                ((a.y + b.y + c.y) / 3.0) as f32,
            );
            outline.contains(centroid)
        })
        .map(|face| face.vertices().map(|v| index_of[&v.fix().index()]))
        .collect()
}

fn to_y_up(p: Vec3) -> Vec3 {
    Vec3::new(p.x, p.z, -p.y)
}

/// A point of a Y-up mesh file (ours, or FürElise's `piano_meshes/`) in the piano frame, before
/// the [`PianoMesh::z_shift`] that puts the white tops at `z = 0`. Only meshes are Y-up: the
/// FürElise joints are stored in the piano frame already.
pub fn from_y_up(p: Vec3) -> Vec3 {
    Vec3::new(p.x, -p.z, p.y)
}

/// Writes `-0.0` as `0.0`, so files do not differ by the sign of a zero.
fn clean_zero(v: f32) -> f32 {
    if v == 0.0 { 0.0 } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Location;

    #[test]
    fn every_standard_key_mesh_is_closed_and_covers_its_outline() {
        let piano = PianoMesh::standard();
        for (mesh, shape) in piano.keys().iter().zip(Keyboard::standard().keys()) {
            assert_eq!(
                mesh.unmatched_edges(),
                Vec::<[u32; 2]>::new(),
                "{} is not closed",
                mesh.key
            );
            // The top triangles' area is the outline's: nothing missing, nothing extra (to
            // what f32 corners a metre along the keyboard allow: a few parts in 10⁵).
            let top_area: f32 = mesh
                .triangles
                .iter()
                .map(|t| t.map(|i| mesh.vertices[i as usize]))
                .filter(|[a, b, c]| a.z == shape.top_z && b.z == shape.top_z && c.z == shape.top_z)
                .map(|[a, b, c]| (b - a).cross(c - a).z / 2.0)
                .sum();
            assert!(
                (top_area / shape.outline.area() - 1.0).abs() < 5e-5,
                "{}: {top_area} vs {}",
                mesh.key,
                shape.outline.area()
            );
        }
    }

    #[test]
    fn a_mesh_with_a_missing_triangle_is_not_closed() {
        let mut mesh = PianoMesh::standard().key(Key::C4).clone();
        mesh.triangles.pop();
        assert_eq!(mesh.unmatched_edges().len(), 3);
    }

    #[test]
    fn obj_round_trip_gives_the_same_geometry_and_keyboard() {
        let piano = PianoMesh::standard();
        let c4 = piano.key(Key::C4);
        let back = KeyMesh::from_obj(Key::C4, &c4.to_obj(), Path::new("39.obj")).unwrap();
        assert_eq!(back.triangles, c4.triangles);
        for (a, b) in back.vertices.iter().zip(&c4.vertices) {
            assert!(a.distance(*b) < 1e-7, "{a} vs {b}");
        }
        let shape = back.shape().unwrap();
        let original = Keyboard::standard().key(Key::C4).clone();
        assert_eq!(
            shape.outline.points().len(),
            original.outline.points().len()
        );
        assert!((shape.outline.area() / original.outline.area() - 1.0).abs() < 1e-5);
        assert_eq!(shape.top_z, original.top_z);
    }

    #[test]
    fn y_up_files_are_rotated_into_the_piano_frame() {
        // One triangle in a Y-up file at height 0.02 (file y) and keyboard position 0.3 (file −z).
        let text = "v 0 0.02 -0.3\nv 0.1 0.02 -0.3\nv 0 0.02 -0.31\nf 1 2 3\n";
        let mesh = KeyMesh::from_obj(Key::A0, text, Path::new("0.obj")).unwrap();
        assert_eq!(mesh.vertices[0], Vec3::new(0.0, 0.3, 0.02));
        assert_eq!(mesh.vertices[2], Vec3::new(0.0, 0.31, 0.02));
    }

    #[test]
    fn malformed_obj_lines_are_reported_with_their_line_number() {
        let err =
            KeyMesh::from_obj(Key::A0, "v 0 0 0\nv 1 0 nan\n", Path::new("0.obj")).unwrap_err();
        assert_eq!(err.location, Some(Location::Line(2)));
        assert!(err.to_string().contains("not finite"), "{err}");
        let err = KeyMesh::from_obj(Key::A0, "v 0 0 0\nv 1 0 0\nf 1 2 3\n", Path::new("0.obj"))
            .unwrap_err();
        assert!(
            err.to_string()
                .starts_with("0.obj, line 3: face corner `3`"),
            "{err}"
        );
        let err = KeyMesh::from_obj(Key::A0, "v 0 zero 0\n", Path::new("0.obj")).unwrap_err();
        assert_eq!(err.location, Some(Location::Line(1)));
        assert!(KeyMesh::from_obj(Key::A0, "# nothing\n", Path::new("0.obj")).is_err());
    }

    #[test]
    fn quads_and_slash_indices_are_read() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 0 -1\nv 0 0 -1\nvn 0 1 0\nf 1//1 2//1 3//1 -1//1\n";
        let mesh = KeyMesh::from_obj(Key::A0, text, Path::new("0.obj")).unwrap();
        // Two triangles covering the square, facing where the quad faces (up).
        assert_eq!(mesh.triangles.len(), 2);
        let areas: Vec<f32> = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
                (b - a).cross(c - a).z / 2.0
            })
            .collect();
        assert!(areas.iter().all(|&a| a > 0.0), "{areas:?}");
        assert!((areas.iter().sum::<f32>() - 1.0).abs() < 1e-6, "{areas:?}");
    }
}
