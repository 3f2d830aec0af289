//! A uniform grid over the keyboard seen from above that knows, for most of its cells, which key
//! (or no key) lies under every point of the cell — so most fingertips need no triangle test
//! and no BVH traversal at all.
//!
//! A cell is settled only when the answer is certain for every point that can land in it: a
//! top triangle of one key contains the whole cell with room to spare and no other key's
//! triangle comes near it (that key), or no triangle comes near it (no key). Every other cell —
//! along the key edges, the gaps, the notches — is left to the exact test
//! ([`crate::contact::ContactGeometry::key_below`]). "Room to spare" is [`MARGIN`], far more
//! than the rounding of the `f32` arithmetic the exact test and the cell lookup do, so a settled
//! cell can never disagree with the exact test.

use data_schema::Key;
use glam::{DVec2, Vec2, Vec3};

/// What the grid knows about a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cell {
    /// No key lies under it.
    NoKey,
    /// This key lies under it.
    Key(Key),
    /// Near an edge: ask the exact test.
    Unsettled,
}

/// Cell side, metres: half the 1 mm gap between white keys. Measured on the full simulated
/// corpus: 1 mm cells leave a fifth of the lookups to the exact test, 0.5 mm cells take 20 ms to
/// classify for the standard keyboard, 0.25 mm cells 90 ms for no faster scoring overall.
const CELL: f64 = 0.000_5;

/// How far inside (or outside) a triangle every point of a cell must be for the cell to be
/// settled, metres. The exact test's `f32` rounding at keyboard coordinates (about 1.2 m) is
/// well under a micrometre.
const MARGIN: f64 = 5e-6;

/// Cells are widened by this on every side before they are classified, metres: a point close
/// to a cell border may be looked up in its neighbour through the rounding of the lookup.
const LOOKUP_SLOP: f64 = 1e-6;

/// More cells than this (a mesh far larger than a keyboard) and the cells grow instead.
const MAX_CELLS: usize = 1 << 23;

const NO_KEY: u8 = u8::MAX;
const UNSETTLED: u8 = u8::MAX - 1;

/// The grid. Cell `(i, j)` covers `origin + [i, i + 1) × cell` in X and `[j, j + 1)` in Y.
pub struct KeyGrid {
    origin: Vec2,
    inverse_cell: f32,
    nx: usize,
    ny: usize,
    /// Row-major by Y then X: a key index, [`NO_KEY`] or [`UNSETTLED`].
    cells: Vec<u8>,
}

/// How a triangle and a (widened) cell lie to each other.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Overlap {
    /// No point of the cell is in the triangle (nor within the margin of it).
    Apart,
    /// Every point of the cell is in the triangle, at least the margin from its edges.
    Contains,
    /// Anything else.
    Partial,
}

impl KeyGrid {
    /// Classifies every cell against the upward-facing key triangles `tops`.
    pub fn new(tops: &[([Vec3; 3], Key)]) -> KeyGrid {
        let points = || {
            tops.iter()
                .flat_map(|(v, _)| v.iter().map(|p| p.truncate().as_dvec2()))
        };
        let min = points().fold(DVec2::INFINITY, DVec2::min);
        let max = points().fold(DVec2::NEG_INFINITY, DVec2::max);
        if tops.is_empty() {
            return KeyGrid {
                origin: Vec2::ZERO,
                inverse_cell: 1.0,
                nx: 0,
                ny: 0,
                cells: Vec::new(),
            };
        }
        // Two cells of border: a point outside the grid is far from every triangle.
        let extent = max - min;
        let mut cell = CELL;
        while ((extent.x / cell) as usize + 4) * ((extent.y / cell) as usize + 4) > MAX_CELLS {
            cell *= 2.0;
        }
        let origin = min - DVec2::splat(2.0 * cell);
        let nx = (extent.x / cell) as usize + 4;
        let ny = (extent.y / cell) as usize + 4;
        // Per cell: the first key seen touching it, whether another key touches it too, and
        // whether a triangle of the first key contains it whole.
        let mut first: Vec<Option<Key>> = vec![None; nx * ny];
        let mut mixed = vec![false; nx * ny];
        let mut contained = vec![false; nx * ny];
        for (v, key) in tops {
            let Some(triangle) = Edges::new(&v.map(|p| p.truncate().as_dvec2())) else {
                continue;
            };
            let (lo, hi) = (triangle.lo, triangle.hi);
            let reach = MARGIN + LOOKUP_SLOP;
            let index =
                |x: f64, o: f64, n: usize| (((x - o) / cell).floor().max(0.0) as usize).min(n - 1);
            let (i0, i1) = (
                index(lo.x - reach, origin.x, nx),
                index(hi.x + reach, origin.x, nx),
            );
            let (j0, j1) = (
                index(lo.y - reach, origin.y, ny),
                index(hi.y + reach, origin.y, ny),
            );
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c0 = origin + DVec2::new(i as f64, j as f64) * cell - LOOKUP_SLOP;
                    let c1 =
                        origin + DVec2::new(i as f64 + 1.0, j as f64 + 1.0) * cell + LOOKUP_SLOP;
                    let overlap = triangle.overlap(c0, c1);
                    if overlap == Overlap::Apart {
                        continue;
                    }
                    let at = j * nx + i;
                    match first[at] {
                        None => first[at] = Some(*key),
                        Some(k) if k != *key => mixed[at] = true,
                        Some(_) => {}
                    }
                    if overlap == Overlap::Contains {
                        contained[at] = true;
                    }
                }
            }
        }
        let cells = (0..nx * ny)
            .map(|at| match first[at] {
                None => NO_KEY,
                Some(key) if contained[at] && !mixed[at] => key.index() as u8,
                Some(_) => UNSETTLED,
            })
            .collect();
        KeyGrid {
            origin: origin.as_vec2(),
            inverse_cell: (1.0 / cell) as f32,
            nx,
            ny,
            cells,
        }
    }

    /// What the grid knows about the point `p`.
    pub fn at(&self, p: Vec2) -> Cell {
        let (fx, fy) = (
            (p.x - self.origin.x) * self.inverse_cell,
            (p.y - self.origin.y) * self.inverse_cell,
        );
        // Written so that NaN lands outside too.
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.nx as f32 && fy < self.ny as f32) {
            return Cell::NoKey;
        }
        match self.cells[fy as usize * self.nx + fx as usize] {
            NO_KEY => Cell::NoKey,
            UNSETTLED => Cell::Unsettled,
            k => Cell::Key(Key::new(i64::from(k)).expect("cells hold key indices")),
        }
    }
}

/// A triangle as the classification needs it: its bounding box and, per edge, the inward unit
/// normal `n` and offset `o`, so that `n · q − o` is the signed distance of `q` inside that edge.
struct Edges {
    lo: DVec2,
    hi: DVec2,
    edges: [(DVec2, f64); 3],
}

impl Edges {
    /// `None` for a degenerate triangle (which contains no point: see `surface_z`).
    fn new(t: &[DVec2; 3]) -> Option<Edges> {
        let mut edges = [(DVec2::ZERO, 0.0); 3];
        for (e, edge) in edges.iter_mut().enumerate() {
            let (from, to) = (t[e], t[(e + 1) % 3]);
            // Counter-clockwise: the inside is to the left of each edge.
            let n = (to - from).perp().try_normalize()?;
            *edge = (n, n.dot(from));
        }
        Some(Edges {
            lo: t[0].min(t[1]).min(t[2]),
            hi: t[0].max(t[1]).max(t[2]),
            edges,
        })
    }

    /// How the triangle and the box `c0..c1` lie to each other, with [`MARGIN`] to spare either
    /// way. The distance to an edge line is affine, so over a box it is extreme at the corner
    /// the normal points to (or from); separating along the box's own axes is the bounding-box
    /// test, so this is the full separating-axis test.
    fn overlap(&self, c0: DVec2, c1: DVec2) -> Overlap {
        if self.lo.x > c1.x + MARGIN
            || self.lo.y > c1.y + MARGIN
            || self.hi.x < c0.x - MARGIN
            || self.hi.y < c0.y - MARGIN
        {
            return Overlap::Apart;
        }
        let mut contains = true;
        for &(n, o) in &self.edges {
            let pick = |toward: bool| {
                DVec2::new(
                    if (n.x > 0.0) == toward { c1.x } else { c0.x },
                    if (n.y > 0.0) == toward { c1.y } else { c0.y },
                )
            };
            let (farthest, nearest) = (n.dot(pick(true)) - o, n.dot(pick(false)) - o);
            if farthest < -MARGIN {
                return Overlap::Apart;
            }
            contains &= nearest > MARGIN;
        }
        if contains {
            Overlap::Contains
        } else {
            Overlap::Partial
        }
    }
}
