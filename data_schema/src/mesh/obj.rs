//! Wavefront OBJ text as key meshes: what Blender writes (FürElise's `piano_meshes/`) and what
//! we write ([`super::KeyMesh::to_obj`]).
//!
//! Read: `v` lines (three finite coordinates), `f` lines of three or more corners (`v`,
//! `v/vt`, `v//vn`, `v/vt/vn`, negative indices counting back), everything else (`vt`, `vn`,
//! `o`, `s`, `usemtl`, `mtllib`, comments) ignored as OBJ allows. Vertices closer than
//! [`WELD`] are one vertex. Each face is triangulated by ear clipping in its own plane, so a
//! non-convex n-gon (a key's L-shaped side) gives triangles inside it only, where a fan from its
//! first corner would cover what lies outside.

use super::KeyMesh;
use crate::key::Key;
use crate::{DataError, Location};
use glam::{Vec2, Vec3};
use std::path::Path;

/// Vertices closer than this are one: 0.01 mm, a hundredth of the smallest feature of a key and
/// ten times the rounding of an OBJ file's six decimals of metres.
pub const WELD: f32 = 1e-5;

/// Parses Y-up OBJ text into the mesh of `key` (see the module's doc); `path` names the file in
/// errors.
pub fn read(key: Key, text: &str, path: &Path) -> Result<KeyMesh, DataError> {
    let mut vertices = Vec::new();
    let mut faces: Vec<Vec<u32>> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let at = Location::Line(i + 1);
        let bad = |m: String| DataError::invalid(path, m).at(at);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let coords: Vec<f32> = words
                    .take(3)
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|e| bad(format!("vertex coordinate: {e}")))?;
                let [x, y, z] = coords[..] else {
                    return Err(bad("a vertex needs three coordinates".into()));
                };
                if ![x, y, z].iter().all(|c| c.is_finite()) {
                    return Err(bad(format!("vertex ({x}, {y}, {z}) is not finite")));
                }
                vertices.push(super::from_y_up(Vec3::new(x, y, z)));
            }
            Some("f") => {
                let corners: Vec<u32> = words
                    .map(|w| {
                        index(w, vertices.len()).ok_or_else(|| {
                            bad(format!("face corner `{w}` is not a vertex defined above"))
                        })
                    })
                    .collect::<Result<_, _>>()?;
                if corners.len() < 3 {
                    return Err(bad("a face needs at least three corners".into()));
                }
                faces.push(corners);
            }
            _ => {}
        }
    }
    if faces.is_empty() {
        return Err(DataError::invalid(path, "no faces"));
    }
    let (vertices, canonical) = weld(&vertices);
    let triangles = faces
        .iter()
        .flat_map(|face| {
            let corners: Vec<u32> = face.iter().map(|&c| canonical[c as usize]).collect();
            triangulate(&vertices, &corners)
        })
        .collect();
    Ok(KeyMesh {
        key,
        vertices,
        triangles,
    })
}

/// The zero-based vertex of a face corner (`v`, `v/vt`, `v//vn`, `v/vt/vn`; negative counts
/// back from the last vertex defined).
fn index(word: &str, defined: usize) -> Option<u32> {
    let index: i64 = word.split('/').next()?.parse().ok()?;
    let zero_based = if index < 0 {
        defined as i64 + index
    } else {
        index - 1
    };
    (0..defined as i64)
        .contains(&zero_based)
        .then_some(zero_based as u32)
}

/// The vertices with those closer than [`WELD`] to an earlier one dropped, and where each of
/// the given vertices went.
fn weld(points: &[Vec3]) -> (Vec<Vec3>, Vec<u32>) {
    let mut kept: Vec<Vec3> = Vec::with_capacity(points.len());
    let canonical = points
        .iter()
        .map(|&p| match kept.iter().position(|&k| k.distance(p) < WELD) {
            Some(i) => i as u32,
            None => {
                kept.push(p);
                (kept.len() - 1) as u32
            }
        })
        .collect();
    (kept, canonical)
}

/// Triangles covering the planar polygon `corners` (indices into `vertices`, in the face's
/// order), in the same orientation: ear clipping in the polygon's own plane. Corners that
/// repeat or lie on the line through their neighbours add no triangle; a polygon enclosing no
/// area gives none.
pub(super) fn triangulate(vertices: &[Vec3], corners: &[u32]) -> Vec<[u32; 3]> {
    let mut ring: Vec<u32> = corners.to_vec();
    ring.dedup();
    while ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    if ring.len() < 3 {
        return Vec::new();
    }
    // Newell's normal, then a basis of the polygon's plane in which it runs counter-clockwise.
    let mut normal = Vec3::ZERO;
    for (k, &a) in ring.iter().enumerate() {
        let b = ring[(k + 1) % ring.len()];
        normal += vertices[a as usize].cross(vertices[b as usize]);
    }
    let Some(n) = normal.try_normalize() else {
        return Vec::new();
    };
    let e1 = n.any_orthonormal_vector();
    let e2 = n.cross(e1);
    let flat = |i: u32| {
        let p = vertices[i as usize];
        Vec2::new(p.dot(e1), p.dot(e2))
    };
    let size = ring
        .iter()
        .map(|&i| flat(i))
        .fold((Vec2::MAX, Vec2::MIN), |(lo, hi), p| (lo.min(p), hi.max(p)));
    let eps = (size.1 - size.0).max_element().max(1e-6) * 1e-6;
    let mut out = Vec::with_capacity(ring.len() - 2);
    while ring.len() > 3 {
        let m = ring.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
            let (pa, pb, pc) = (flat(a), flat(b), flat(c));
            if (pb - pa).perp_dot(pc - pb) <= eps * eps {
                return false;
            }
            !ring
                .iter()
                .any(|&o| o != a && o != b && o != c && strictly_inside(flat(o), pa, pb, pc, eps))
        });
        match ear {
            Some(k) => {
                let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
                out.push([a, b, c]);
                ring.remove(k);
            }
            None => {
                // No ear: what is left has a corner on a line (drop it) or is not simple (close it
                // as a fan rather than lose the face).
                let straight = (0..m).find(|&k| {
                    let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
                    let (pa, pb, pc) = (flat(a), flat(b), flat(c));
                    (pb - pa).perp_dot(pc - pb).abs() <= eps * eps
                });
                match straight {
                    Some(k) => {
                        ring.remove(k);
                    }
                    None => {
                        out.extend((1..m - 1).map(|j| [ring[0], ring[j], ring[j + 1]]));
                        return out;
                    }
                }
            }
        }
    }
    let (pa, pb, pc) = (flat(ring[0]), flat(ring[1]), flat(ring[2]));
    if (pb - pa).perp_dot(pc - pb) > eps * eps {
        out.push([ring[0], ring[1], ring[2]]);
    }
    out
}

/// Whether `p` lies inside the counter-clockwise triangle `a b c`, not on its edges.
fn strictly_inside(p: Vec2, a: Vec2, b: Vec2, c: Vec2, eps: f32) -> bool {
    let side = |u: Vec2, v: Vec2| (v - u).perp_dot(p - u);
    side(a, b) > eps * eps && side(b, c) > eps * eps && side(c, a) > eps * eps
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The area of each triangle, counter-clockwise in the XY plane.
    fn areas(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Vec<f32> {
        triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                (b - a).cross(c - a).z / 2.0
            })
            .collect()
    }

    #[test]
    fn a_non_convex_polygon_is_covered_by_triangles_inside_it_only() {
        // An L: 2 × 2 with the upper right quarter cut away, started where a fan from the
        // first corner would cover the missing quarter (and give a triangle of negative area).
        let pts: Vec<Vec3> = [
            (2.0, 0.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
            (0.0, 0.0),
        ]
        .iter()
        .map(|&(x, y)| Vec3::new(x, y, 0.0))
        .collect();
        let corners: Vec<u32> = (0..6).collect();
        let t = triangulate(&pts, &corners);
        let a = areas(&pts, &t);
        assert!(a.iter().all(|&a| a > 0.0), "{a:?}");
        assert!((a.iter().sum::<f32>() - 3.0).abs() < 1e-6, "{a:?}");
        for tri in &t {
            let c = tri.map(|i| pts[i as usize]).iter().sum::<Vec3>() / 3.0;
            assert!(
                !(c.x > 1.0 && c.y > 1.0),
                "a triangle in the cut-away quarter: {tri:?}"
            );
        }
    }

    #[test]
    fn collinear_and_repeated_corners_add_nothing_and_a_flat_polygon_gives_nothing() {
        let pts: Vec<Vec3> = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]
            .iter()
            .map(|&(x, y)| Vec3::new(x, y, 0.0))
            .collect();
        let t = triangulate(&pts, &[0, 1, 1, 2, 3, 4]);
        assert!((areas(&pts, &t).iter().sum::<f32>() - 2.0).abs() < 1e-6);
        assert!(triangulate(&pts, &[0, 1, 2]).is_empty());
    }

    #[test]
    fn vertices_closer_than_the_weld_tolerance_are_one() {
        let (kept, canonical) = weld(&[
            Vec3::ZERO,
            Vec3::new(1e-6, 0.0, 0.0),
            Vec3::new(1e-4, 0.0, 0.0),
        ]);
        assert_eq!(kept.len(), 2);
        assert_eq!(canonical, vec![0, 0, 1]);
    }
}
