//! A key's top surface, as key contact needs it: its outline seen from above, its rest height,
//! and nothing of the rest of the mesh.
//!
//! Key contact asks one thing of a mesh: where its top is. A watertight volume is not needed,
//! and real meshes are not one: FürElise's (Blender exports) have T-junctions where a side's
//! n-gon runs one long edge beside two or three shorter ones, and rounded tops of several strips
//! of quads. So closedness is judged only where it matters, and the rule is:
//!
//! - **The top** is the upward-facing triangles (normal within 60° of +Z) whose corners all lie
//!   within [`TOP_BAND`] (3 mm) of the key's highest point: the strips of a rounded top (0.3 mm
//!   deep on a real white key) are in it, a shelf or a key's body 5 mm lower is not.
//! - **Its outline** is the boundary of those triangles' union seen from above: edges that no
//!   other top triangle shares once each edge is split at the top's corners that lie on it
//!   (T-junctions inside the top), walked into loops; the loop of largest area. A rounded top
//!   gives the outline a flat one would; its **rest height** is the highest point.
//! - **Closed where it matters:** every stretch of that outline must be an edge of some face
//!   going down from the top (a side, the front, a step): a top whose side is missing is an open
//!   shell, not a key, and is refused naming the stretch. Collinear edges of the faces below
//!   together cover a stretch (T-junctions on the rim).

use crate::keyboard::Outline;
use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// Faces within this height of a key's highest point are its top: 3 mm, ten times a real
/// rounded top's depth and under half the lowest step below a real top (5.2 mm to the shelf
/// beside a black key in FürElise's meshes; 10 mm to a black key's top from a white one).
pub const TOP_BAND: f32 = 0.003;

/// A triangle looks up when its normal lies within 60° of +Z (the z part of the unit normal
/// above cos 60°).
const UPWARD: f32 = 0.5;

/// How close, in metres, a corner must lie to an edge to split it, and a face's edge to an
/// outline's stretch to cover it: 0.05 mm, far above float noise in an OBJ file's six decimals
/// of metres, far below any feature of a key.
const ON_EDGE: f32 = 5e-5;

/// What is wrong with a mesh as a key's top.
#[derive(Clone, Debug, PartialEq)]
pub enum TopError {
    /// No triangle faces up: not a key (or a file that is not Y-up).
    NoUpwardFace,
    /// The top's triangles enclose no area.
    NoOutline,
    /// A stretch of the top's outline is the edge of no face going down.
    Open {
        /// The stretch, piano frame, metres.
        from: Vec2,
        /// See `from`.
        to: Vec2,
    },
}

impl std::fmt::Display for TopError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mm = |p: Vec2| format!("({:.1}, {:.1}) mm", p.x * 1000.0, p.y * 1000.0);
        match self {
            TopError::NoUpwardFace => write!(
                f,
                "no face looks up: this is not a key's mesh (or not a Y-up file, as FürElise's are)"
            ),
            TopError::NoOutline => write!(
                f,
                "the faces within {} mm of its highest point enclose no area: no top to press",
                TOP_BAND * 1000.0
            ),
            TopError::Open { from, to } => write!(
                f,
                "its top is open from {} to {} (x, y): no face goes down from that edge (a side \
                 or the front is missing), so no top outline can be trusted",
                mm(*from),
                mm(*to)
            ),
        }
    }
}

/// The top of the mesh (`vertices`, `triangles` counter-clockwise from outside): its outline and
/// its highest point, by the rule of the module's doc.
pub fn top(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Result<(Outline, f32), TopError> {
    let normal = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        (b - a).cross(c - a)
    };
    let up = |t: &[u32; 3]| {
        let n = normal(t);
        n.length() > 0.0 && n.z > UPWARD * n.length()
    };
    if !triangles.iter().any(up) {
        return Err(TopError::NoUpwardFace);
    }
    let highest = vertices.iter().map(|v| v.z).fold(f32::MIN, f32::max);
    let in_band = |i: u32| vertices[i as usize].z >= highest - TOP_BAND;
    let (top, below): (Vec<&[u32; 3]>, Vec<&[u32; 3]>) = triangles
        .iter()
        .partition(|t| up(t) && t.iter().all(|&i| in_band(i)));
    let flat = |i: u32| vertices[i as usize].truncate();
    // The corners of the top, to split the top's edges at (T-junctions inside it).
    let mut corners: Vec<u32> = top.iter().flat_map(|t| t.iter().copied()).collect();
    corners.sort_unstable();
    corners.dedup();
    let mut count: HashMap<(u32, u32), i32> = HashMap::new();
    for &&[a, b, c] in &top {
        for (from, to) in [(a, b), (b, c), (c, a)] {
            for (u, v) in split(from, to, &corners, &flat) {
                *count.entry((u, v)).or_default() += 1;
            }
        }
    }
    // A stretch shared by two top triangles runs both ways; the outline's runs one way.
    let mut next: HashMap<u32, u32> = HashMap::new();
    let mut boundary: Vec<(u32, u32)> = count
        .keys()
        .filter(|&&(u, v)| !count.contains_key(&(v, u)))
        .copied()
        .collect();
    boundary.sort_unstable();
    for &(u, v) in &boundary {
        next.entry(u).or_insert(v);
    }
    let mut best: Option<(f32, Vec<u32>)> = None;
    let mut seen = std::collections::HashSet::new();
    for &(start, _) in &boundary {
        let mut ring = Vec::new();
        let mut at = start;
        while seen.insert(at) {
            ring.push(at);
            match next.get(&at) {
                Some(&n) => at = n,
                None => break,
            }
        }
        if at != start || ring.len() < 3 {
            continue;
        }
        let points: Vec<Vec2> = ring.iter().map(|&i| flat(i)).collect();
        let area = signed_area(&points).abs();
        if best.as_ref().is_none_or(|(a, _)| area > *a) {
            best = Some((area, ring));
        }
    }
    let (_, ring) = best.ok_or(TopError::NoOutline)?;
    // Closed where it matters: each stretch of the outline is an edge of a face below it.
    let edges_below: Vec<(Vec3, Vec3)> = below
        .iter()
        .flat_map(|&&[a, b, c]| [(a, b), (b, c), (c, a)])
        .map(|(a, b)| (vertices[a as usize], vertices[b as usize]))
        .collect();
    for (k, &u) in ring.iter().enumerate() {
        let v = ring[(k + 1) % ring.len()];
        let (p, q) = (vertices[u as usize], vertices[v as usize]);
        if !covered(p, q, &edges_below) {
            return Err(TopError::Open {
                from: p.truncate(),
                to: q.truncate(),
            });
        }
    }
    let outline = Outline::new(simplify(ring.iter().map(|&i| flat(i)).collect()))
        .ok_or(TopError::NoOutline)?;
    Ok((outline, highest))
}

/// The edge `from → to` cut at every corner of `corners` lying on it (seen from above), in order
/// along it.
fn split(from: u32, to: u32, corners: &[u32], flat: &impl Fn(u32) -> Vec2) -> Vec<(u32, u32)> {
    let (a, b) = (flat(from), flat(to));
    let ab = b - a;
    let length = ab.length();
    if length == 0.0 {
        return Vec::new();
    }
    let mut cuts: Vec<(f32, u32)> = corners
        .iter()
        .filter(|&&c| c != from && c != to)
        .filter_map(|&c| {
            let p = flat(c);
            let t = (p - a).dot(ab) / (length * length);
            let off = (a + t * ab).distance(p);
            (off <= ON_EDGE && t * length > ON_EDGE && (1.0 - t) * length > ON_EDGE)
                .then_some((t, c))
        })
        .collect();
    cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut chain = vec![from];
    chain.extend(cuts.iter().map(|&(_, c)| c));
    chain.push(to);
    chain.windows(2).map(|w| (w[0], w[1])).collect()
}

/// Whether the segment `p → q` is covered by edges of `edges` lying along it (within
/// [`ON_EDGE`]).
fn covered(p: Vec3, q: Vec3, edges: &[(Vec3, Vec3)]) -> bool {
    let pq = q - p;
    let length = pq.length();
    if length <= ON_EDGE {
        return true;
    }
    let along = |x: Vec3| (x - p).dot(pq) / (length * length);
    let off = |x: Vec3| (p + along(x) * pq).distance(x);
    let mut spans: Vec<(f32, f32)> = edges
        .iter()
        .filter(|(a, b)| off(*a) <= ON_EDGE && off(*b) <= ON_EDGE)
        .map(|(a, b)| {
            let (s, t) = (along(*a), along(*b));
            (s.min(t), s.max(t))
        })
        .collect();
    spans.sort_by(|x, y| x.0.total_cmp(&y.0));
    let slack = ON_EDGE / length;
    let mut reached = 0.0f32;
    for (s, t) in spans {
        if s > reached + slack {
            break;
        }
        reached = reached.max(t);
    }
    reached >= 1.0 - slack
}

fn signed_area(points: &[Vec2]) -> f32 {
    let n = points.len();
    (0..n)
        .map(|i| points[i].perp_dot(points[(i + 1) % n]))
        .sum::<f32>()
        / 2.0
}

/// Drops corners that lie on the straight line through their neighbours (within [`ON_EDGE`]).
pub(crate) fn simplify(ring: Vec<Vec2>) -> Vec<Vec2> {
    let n = ring.len();
    (0..n)
        .filter(|&i| {
            let (prev, here, next) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
            let chord = next - prev;
            let length = chord.length();
            length == 0.0 || (here - prev).perp_dot(chord).abs() / length > ON_EDGE / 10.0
        })
        .map(|i| ring[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box 0.1 × 0.02 m, 0.01 high, with a top of two strips at 0.010 and 0.0098 m: (vertices,
    /// triangles), closed.
    fn rounded_box() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v = vec![
            Vec3::new(0.0, 0.0, 0.0098),  // 0 top back-left
            Vec3::new(0.05, 0.0, 0.010),  // 1 top middle-left
            Vec3::new(0.1, 0.0, 0.0098),  // 2 top front-left
            Vec3::new(0.1, 0.02, 0.0098), // 3 top front-right
            Vec3::new(0.05, 0.02, 0.010), // 4
            Vec3::new(0.0, 0.02, 0.0098), // 5
            Vec3::new(0.0, 0.0, 0.0),     // 6 bottom
            Vec3::new(0.1, 0.0, 0.0),     // 7
            Vec3::new(0.1, 0.02, 0.0),    // 8
            Vec3::new(0.0, 0.02, 0.0),    // 9
        ];
        let t = vec![
            [0, 1, 4],
            [0, 4, 5],
            [1, 2, 3],
            [1, 3, 4], // top strips
            [6, 9, 8],
            [6, 8, 7], // bottom
            [0, 6, 7],
            [0, 7, 1],
            [1, 7, 2], // left side (y = 0) as a fan from its corners
            [3, 8, 9],
            [3, 9, 4],
            [4, 9, 5], // right side
            [2, 7, 8],
            [2, 8, 3], // front
            [5, 9, 6],
            [5, 6, 0], // back
        ];
        (v, t)
    }

    #[test]
    fn a_rounded_top_gives_the_outline_a_flat_one_would_and_its_highest_point() {
        let (v, t) = rounded_box();
        let (outline, height) = top(&v, &t).unwrap();
        assert_eq!(outline.points().len(), 4, "{outline:?}");
        assert!((outline.area() - 0.1 * 0.02).abs() < 1e-9);
        assert_eq!(height, 0.010);
    }

    #[test]
    fn a_t_junction_on_the_rim_is_covered_and_a_missing_side_is_refused() {
        let (mut v, mut t) = rounded_box();
        // The left side as one long bottom edge beside two shorter ones: replace it by faces
        // whose top corners stop at the strip edge (1) only on one of them.
        t.retain(|f| !matches!(f, [0, 6, 7] | [0, 7, 1] | [1, 7, 2]));
        v.push(Vec3::new(0.05, 0.0, 0.0)); // 10: a corner on the bottom edge
        t.extend([[0, 6, 10], [0, 10, 1], [1, 10, 7], [1, 7, 2]]);
        assert!(top(&v, &t).is_ok());
        // The right side gone: open.
        t.retain(|f| !matches!(f, [3, 8, 9] | [3, 9, 4] | [4, 9, 5]));
        match top(&v, &t) {
            Err(TopError::Open { from, to }) => {
                assert_eq!((from.y, to.y), (0.02, 0.02), "{from} {to}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_mesh_without_an_upward_face_has_no_top() {
        let (v, t) = rounded_box();
        let flipped: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
        // Everything inside out: the bottom now looks up, but lies 10 mm under the highest point.
        assert_eq!(top(&v, &flipped).unwrap_err(), TopError::NoOutline);
        let walls: Vec<[u32; 3]> = t[6..].to_vec();
        assert_eq!(top(&v, &walls).unwrap_err(), TopError::NoUpwardFace);
    }
}
