//! Contact geometry: the key under a fingertip, from the key meshes, and the press rule.

use crate::key_grid::{Cell, KeyGrid};
use data_schema::Key;
use data_schema::mesh::PianoMesh;
use data_schema::units::mm_to_m;
use glam::{Vec2, Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use std::time::Duration;

/// Press thresholds: a fingertip over key `k` presses it when its height `z` is below the
/// threshold of `k`'s colour. Both are heights in the piano frame (from the white-key top plane
/// `z = 0`), in metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Thresholds {
    /// For white keys.
    pub white: f32,
    /// For black keys.
    pub black: f32,
}

impl Thresholds {
    /// The paper's thresholds, calibrated against the Yamaha Disklavier DS7X ENPRO's 8 mm trigger
    /// depth: −1.19 mm for white keys, +10.38 mm for black keys (2.12 mm below the black top).
    /// Written through [`mm_to_m`] so that `disklavier` and `white=-1.19,black=10.38` are the same
    /// bits (the literal -0.00119 is one ulp away from -1.19 / 1000).
    pub const DISKLAVIER: Thresholds = Thresholds {
        white: mm_to_m(-1.19),
        black: mm_to_m(10.38),
    };

    /// Parses `disklavier` or `white=-1.19,black=10.38` (millimetres, either order).
    pub fn parse(text: &str) -> Result<Thresholds, String> {
        if text.trim() == "disklavier" {
            return Ok(Thresholds::DISKLAVIER);
        }
        let (mut white, mut black) = (None, None);
        for part in text.split(',') {
            let (name, value) = part
                .split_once('=')
                .ok_or_else(|| format!("`{part}`: expected white=MM or black=MM"))?;
            let mm: f32 = value
                .trim()
                .parse()
                .map_err(|_| format!("`{value}` is not a number of millimetres"))?;
            if !mm.is_finite() {
                return Err(format!("`{value}` is not a finite number of millimetres"));
            }
            match name.trim() {
                "white" => white = Some(mm_to_m(mm)),
                "black" => black = Some(mm_to_m(mm)),
                other => return Err(format!("`{other}`: expected white or black")),
            }
        }
        match (white, black) {
            (Some(white), Some(black)) => Ok(Thresholds { white, black }),
            _ => Err("give both thresholds: white=MM,black=MM, or `disklavier`".into()),
        }
    }

    /// The threshold for `key`'s colour.
    pub fn for_key(&self, key: Key) -> f32 {
        if key.is_black() {
            self.black
        } else {
            self.white
        }
    }

    /// The higher of the two: a fingertip above it presses nothing.
    pub fn highest(&self) -> f32 {
        self.white.max(self.black)
    }
}

/// What lies under a point of the keyboard.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyHit {
    /// The key whose top surface a ray straight down meets first.
    pub key: Key,
    /// Height of that surface at the point, at rest.
    pub surface_z: f32,
}

/// A BVH over the upward-facing triangles of the 88 key meshes (generated or a real piano's).
/// Walls and bottoms are left out: a ray straight down can only ever meet a top first.
pub struct ContactGeometry {
    bvh: Bvh2,
    /// Triangles in BVH primitive order, with their key.
    triangles: Vec<([Vec3; 3], Key)>,
    /// The same triangles grouped by key: `by_key[k]` indexes `key_triangles`.
    by_key: Vec<std::ops::Range<usize>>,
    key_triangles: Vec<[Vec3; 3]>,
    ray_origin_z: f32,
    /// Answers "which key" without a triangle test away from edges.
    grid: KeyGrid,
}

/// Slack for points exactly on a triangle edge (square metres of the edge function: nanometres
/// at key scale). Both triangles sharing a diagonal then claim the point, which is harmless
/// (same key); Möller–Trumbore's non-watertight edges would let it fall through.
const EDGE_SLACK: f32 = 1e-9;

/// Widening of every BVH box in X and Y, metres. obvhs inverts a zero direction component as
/// 1/ε, so its box test sees our vertical ray as leaning 1.2e-7 m per metre travelled and missed
/// points that close inside a box face (found against the numpy baseline on the full corpus).
/// Wider boxes only let more triangles reach the exact test in `surface_z`.
const BOX_PAD: f32 = 1e-5;

impl ContactGeometry {
    /// Builds the BVH for `piano`.
    pub fn new(piano: &PianoMesh) -> ContactGeometry {
        let mut tops = Vec::new();
        for mesh in piano.keys() {
            for t in &mesh.triangles {
                let v = t.map(|i| mesh.vertices[i as usize]);
                if (v[1] - v[0]).cross(v[2] - v[0]).z > 0.0 {
                    tops.push((v, mesh.key));
                }
            }
        }
        let obvhs_tris: Vec<Triangle> = tops
            .iter()
            .map(|(v, _)| Triangle {
                v0: v[0].into(),
                v1: v[1].into(),
                v2: v[2].into(),
            })
            .collect();
        let mut bvh = build_bvh2_from_tris(
            &obvhs_tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        for node in &mut bvh.nodes {
            node.aabb.min -= Vec3A::new(BOX_PAD, BOX_PAD, 0.0);
            node.aabb.max += Vec3A::new(BOX_PAD, BOX_PAD, 0.0);
        }
        let triangles = bvh
            .primitive_indices
            .iter()
            .map(|&i| tops[i as usize])
            .collect();
        let ray_origin_z = tops
            .iter()
            .flat_map(|(v, _)| v.map(|p| p.z))
            .fold(0.0f32, f32::max)
            + 1.0;
        let grid = KeyGrid::new(&tops);
        let mut sorted = tops.clone();
        sorted.sort_by_key(|(_, key)| *key);
        let by_key = Key::all()
            .map(|k| {
                let start = sorted.partition_point(|(_, x)| *x < k);
                start..sorted.partition_point(|(_, x)| *x <= k)
            })
            .collect();
        ContactGeometry {
            bvh,
            triangles,
            by_key,
            key_triangles: sorted.into_iter().map(|(v, _)| v).collect(),
            ray_origin_z,
            grid,
        }
    }

    /// [`ContactGeometry::key_below`], trying `hint`'s top first. Key tops never overlap seen
    /// from above (outlines keep a gap), so a point over one of `hint`'s top triangles is over
    /// `hint` and nothing else: the answer is the BVH's, found without traversing it. A
    /// fingertip is mostly over the key it was over a frame ago.
    pub fn key_below_near(&self, p: Vec2, hint: Option<Key>) -> Option<KeyHit> {
        if let Some(key) = hint {
            let on_top = self.key_triangles[self.by_key[key.index()].clone()]
                .iter()
                .filter_map(|t| surface_z(t, p))
                .reduce(f32::max);
            if let Some(surface_z) = on_top {
                return Some(KeyHit { key, surface_z });
            }
        }
        self.key_below(p)
    }

    /// The key under `p` (an XY point) and its surface height, found by casting a ray straight
    /// down from above the keyboard; `None` over a gap, a white key's notch, or off the keys.
    pub fn key_below(&self, p: Vec2) -> Option<KeyHit> {
        let ray = Ray::new_inf(Vec3A::new(p.x, p.y, self.ray_origin_z), Vec3A::NEG_Z);
        let mut hit = RayHit::none();
        let found = self.bvh.ray_traverse(ray, &mut hit, |_, id| {
            match surface_z(&self.triangles[id].0, p) {
                Some(z) => self.ray_origin_z - z,
                None => f32::INFINITY,
            }
        });
        if !found {
            return None;
        }
        // Recompute the height from the triangle: `origin − t` would lose bits to the subtraction.
        let (triangle, key) = &self.triangles[hit.primitive_id as usize];
        let surface_z = surface_z(triangle, p).unwrap_or(self.ray_origin_z - hit.t);
        Some(KeyHit {
            key: *key,
            surface_z,
        })
    }

    /// The key under `p`, as [`ContactGeometry::key_below`] finds it, looked up in the cell
    /// grid first: only points near an edge need the exact test.
    pub fn key_at(&self, p: Vec2) -> Option<Key> {
        self.key_at_near(p, None)
    }

    /// [`ContactGeometry::key_at`], with the exact test trying `hint` first.
    pub fn key_at_near(&self, p: Vec2, hint: Option<Key>) -> Option<Key> {
        match self.grid.at(p) {
            Cell::NoKey => None,
            Cell::Key(key) => Some(key),
            Cell::Unsettled => self.key_below_near(p, hint).map(|hit| hit.key),
        }
    }

    /// The key a fingertip at `tip` presses under `thresholds`, if any.
    pub fn pressed_key(&self, tip: Vec3, thresholds: &Thresholds) -> Option<Key> {
        self.pressed_key_near(tip, thresholds, &mut None)
    }

    /// [`ContactGeometry::pressed_key`] for a fingertip followed frame by frame: `last` holds
    /// the key it was last over (updated here) and is tried first.
    pub fn pressed_key_near(
        &self,
        tip: Vec3,
        thresholds: &Thresholds,
        last: &mut Option<Key>,
    ) -> Option<Key> {
        // Most fingertips hover: skip the ray for any that could press no key at all.
        if tip.z >= thresholds.highest() {
            return None;
        }
        let key = self.key_at_near(tip.truncate(), *last)?;
        *last = Some(key);
        (tip.z < thresholds.for_key(key)).then_some(key)
    }
}

/// Height of the triangle `v` above `p`, if `p` lies inside it (edges included) seen from above.
fn surface_z(v: &[Vec3; 3], p: Vec2) -> Option<f32> {
    let [a, b, c] = v.map(Vec3::truncate);
    let edge = |from: Vec2, to: Vec2| (to - from).perp_dot(p - from);
    let (wa, wb, wc) = (edge(b, c), edge(c, a), edge(a, b));
    if wa < -EDGE_SLACK || wb < -EDGE_SLACK || wc < -EDGE_SLACK {
        return None;
    }
    let area = wa + wb + wc;
    (area > 0.0).then(|| (wa * v[0].z + wb * v[1].z + wc * v[2].z) / area)
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::keyboard::Keyboard;

    fn key(name: &str) -> Key {
        name.parse().unwrap()
    }

    fn setup() -> (ContactGeometry, Keyboard) {
        (
            ContactGeometry::new(&PianoMesh::standard()),
            Keyboard::standard(),
        )
    }

    #[test]
    fn a_hint_never_changes_the_answer() {
        // Points across C4..E4 (white, black, notches, gaps, off the keys) with every hint:
        // the same key and surface as the BVH alone.
        let (geometry, keyboard) = setup();
        let hints = [
            None,
            Some(key("C4")),
            Some(key("C#4")),
            Some(key("D4")),
            Some(key("A0")),
        ];
        let (y0, y1) = (
            keyboard.key(key("C4")).outline.bounds().0.y - 0.002,
            keyboard.key(key("E4")).outline.bounds().1.y,
        );
        let mut checked = 0;
        for i in 0..=80 {
            for j in 0..=40 {
                let p = Vec2::new(
                    -0.005 + 0.165 * j as f32 / 40.0,
                    y0 + (y1 - y0) * i as f32 / 80.0,
                );
                let plain = geometry.key_below(p);
                for hint in hints {
                    assert_eq!(geometry.key_below_near(p, hint), plain, "{p} hint {hint:?}");
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 81 * 41 * 5);
    }

    /// `key_at` (the cell grid, then the exact test) gives `key_below`'s key at every point
    /// of `points`; returns how many of them the grid settled on its own.
    fn grid_agrees(
        geometry: &ContactGeometry,
        points: impl Iterator<Item = Vec2>,
    ) -> (usize, usize) {
        let (mut settled, mut checked) = (0, 0);
        for p in points {
            let exact = geometry.key_below(p).map(|hit| hit.key);
            assert_eq!(geometry.key_at(p), exact, "at {p}");
            for hint in [None, exact, Some(key("A0"))] {
                assert_eq!(
                    geometry.key_at_near(p, hint),
                    exact,
                    "at {p} with hint {hint:?}"
                );
            }
            settled += usize::from(geometry.grid.at(p) != Cell::Unsettled);
            checked += 1;
        }
        (settled, checked)
    }

    /// An irregular lattice over the whole keyboard and a margin around it (off the 0.5 mm
    /// lattice the standard key edges and the grid's cells sit on).
    fn lattice() -> impl Iterator<Item = Vec2> {
        (0..170).flat_map(|ix| {
            (0..1320).map(move |iy| {
                Vec2::new(
                    -0.005 + ix as f32 * 0.000_997,
                    -0.008 + iy as f32 * 0.000_943,
                )
            })
        })
    }

    /// Points at 0.1 µm to 20 µm on either side of every outline edge, at its ends and middle.
    fn around_edges(keyboard: &Keyboard) -> Vec<Vec2> {
        let mut points = Vec::new();
        for shape in keyboard.keys() {
            for (a, b) in shape.outline.edges() {
                let normal = (b - a).perp().normalize();
                for t in [0.0f32, 0.001, 0.5, 0.999, 1.0] {
                    for d in [1e-7f32, 1e-6, 5e-6, 2e-5] {
                        let on = a.lerp(b, t);
                        points.extend([on + normal * d, on - normal * d]);
                    }
                }
            }
        }
        points
    }

    #[test]
    fn the_cell_grid_gives_the_exact_answer_and_settles_most_of_the_keyboard() {
        let (geometry, keyboard) = setup();
        let (settled, checked) = grid_agrees(&geometry, lattice());
        // What makes the grid worth having: most lookups need no triangle test.
        assert!(settled * 10 > checked * 8, "{settled} of {checked} settled");
        grid_agrees(&geometry, around_edges(&keyboard).into_iter());
    }

    #[test]
    fn the_cell_grid_is_exact_for_a_piano_at_an_angle() {
        // Real meshes are not axis-aligned: turn the standard one by 7° about Z (through
        // OBJ files, as a real piano's would be read).
        let dir = tempfile::tempdir().unwrap();
        let turn = glam::Quat::from_rotation_z(7f32.to_radians());
        for mesh in PianoMesh::standard().keys() {
            let turned = data_schema::mesh::KeyMesh {
                vertices: mesh.vertices.iter().map(|&v| turn * v).collect(),
                ..mesh.clone()
            };
            let path = dir.path().join(PianoMesh::file_name(mesh.key));
            std::fs::write(path, turned.to_obj()).unwrap();
        }
        let piano = PianoMesh::read_dir(dir.path()).unwrap();
        let geometry = ContactGeometry::new(&piano);
        let keyboard = piano.keyboard();
        let points = (0..400).flat_map(|ix| {
            (0..700).map(move |iy| {
                Vec2::new(-0.2 + ix as f32 * 0.000_997, -0.01 + iy as f32 * 0.001_871)
            })
        });
        let (settled, checked) = grid_agrees(&geometry, points);
        assert!(settled * 2 > checked, "{settled} of {checked} settled");
        grid_agrees(&geometry, around_edges(&keyboard).into_iter());
    }

    /// A point over the front part of a white key, on its centre line.
    fn front_of(kb: &Keyboard, name: &str) -> Vec2 {
        Vec2::new(0.12, kb.key(key(name)).centre_y())
    }

    #[test]
    fn a_fingertip_resting_on_a_key_centre_presses_nothing_and_2mm_below_presses_it() {
        let (geo, kb) = setup();
        let t = Thresholds::DISKLAVIER;
        // C8 is a rectangle whose triangulation's diagonal runs through its centre.
        for name in ["C4", "C8", "E4"] {
            let (min, max) = kb.key(key(name)).outline.bounds();
            let centre = (min + max) / 2.0;
            assert_eq!(geo.key_below(centre).map(|h| h.key), Some(key(name)));
            assert_eq!(
                geo.pressed_key(centre.extend(0.0), &t),
                None,
                "{name} at rest height"
            );
            assert_eq!(
                geo.pressed_key(centre.extend(-0.002), &t),
                Some(key(name)),
                "{name} 2 mm down"
            );
        }
        let cs4 = Vec2::new(0.05, kb.key(key("C#4")).centre_y());
        let hit = geo.key_below(cs4).unwrap();
        assert_eq!(hit.key, key("C#4"));
        assert!((hit.surface_z - 0.010).abs() < 1e-6, "{}", hit.surface_z);
        // The black threshold (10.38 mm) lies above FürElise's black tops (10 mm): a tip joint
        // 1 mm over the top presses nothing, one on it presses (its skin is 4 mm further down).
        assert_eq!(
            geo.pressed_key(cs4.extend(0.011), &t),
            None,
            "1 mm above the black top"
        );
        assert_eq!(geo.pressed_key(cs4.extend(0.0100), &t), Some(key("C#4")));
    }

    #[test]
    fn gaps_and_notches_belong_to_no_white_key() {
        let (geo, kb) = setup();
        let (_, e4_max) = kb.key(key("E4")).outline.bounds();
        let gap = Vec2::new(0.12, e4_max.y + 0.0005);
        assert_eq!(geo.key_below(gap), None);
        assert_eq!(
            geo.pressed_key(gap.extend(-0.005), &Thresholds::DISKLAVIER),
            None
        );
        // In C4's notch, between the notch wall and C#4: nothing; on C#4: C#4; never C4.
        let cs4_y = kb.key(key("C#4")).centre_y();
        assert_eq!(geo.key_below(Vec2::new(0.05, cs4_y - 0.0060)), None);
        for dy in [-0.0056f32, -0.003, 0.0, 0.003, 0.0056] {
            assert_eq!(
                geo.key_below(Vec2::new(0.05, cs4_y + dy)).map(|h| h.key),
                Some(key("C#4"))
            );
        }
        assert_eq!(
            geo.key_below(Vec2::new(0.2, 0.5)),
            None,
            "in front of the keyboard"
        );
    }

    #[test]
    fn points_a_hair_inside_a_key_edge_are_on_the_key() {
        // The case the numpy baseline caught: 0.1 µm inside G♯2's edge, where obvhs' box test
        // once missed.
        let (geo, kb) = setup();
        for key in Key::all() {
            let (min, max) = kb.key(key).outline.bounds();
            let x = if key.is_black() { 0.0619 } else { 0.13 };
            for y in [min.y + 1e-7, max.y - 1e-7] {
                assert_eq!(
                    geo.key_below(Vec2::new(x, y)).map(|h| h.key),
                    Some(key),
                    "{key:?} at y = {y}"
                );
            }
        }
    }

    #[test]
    fn the_preset_and_the_typed_millimetres_are_the_same_thresholds() {
        assert_eq!(
            Thresholds::parse("white=-1.19,black=10.38"),
            Ok(Thresholds::DISKLAVIER)
        );
        assert_eq!(
            Thresholds::parse("black=10.38, white=-1.19"),
            Ok(Thresholds::DISKLAVIER)
        );
    }

    #[test]
    fn a_fingertip_exactly_at_the_threshold_does_not_press() {
        let (geo, kb) = setup();
        let t = Thresholds::DISKLAVIER;
        let c4 = front_of(&kb, "C4");
        assert_eq!(
            geo.pressed_key(c4.extend(t.white), &t),
            None,
            "strictly below the threshold presses"
        );
        let below = f32::from_bits(t.white.to_bits() + 1); // the next float down (white is negative)
        assert_eq!(geo.pressed_key(c4.extend(below), &t), Some(Key::C4));
        let cs4 = Vec2::new(0.05, kb.key(key("C#4")).centre_y());
        assert_eq!(geo.pressed_key(cs4.extend(t.black), &t), None);
        assert_eq!(
            geo.pressed_key(cs4.extend(t.black - 1e-6), &t),
            Some(key("C#4"))
        );
    }

    #[test]
    fn the_bvh_agrees_with_the_outline_reference_over_the_whole_keyboard() {
        let (geo, kb) = setup();
        // An irregular grid (off the 0.5 mm lattice the key edges sit on).
        for ix in 0..160 {
            for iy in 0..1300 {
                let p = Vec2::new(
                    -0.002 + ix as f32 * 0.000_997,
                    -0.003 + iy as f32 * 0.000_943,
                );
                assert_eq!(geo.key_below(p).map(|h| h.key), kb.key_at(p), "{p}");
            }
        }
    }

    #[test]
    fn thresholds_parse_from_millimetres() {
        assert_eq!(Thresholds::parse("disklavier"), Ok(Thresholds::DISKLAVIER));
        let t = Thresholds::parse("black=9, white=-2").unwrap();
        assert!((t.white + 0.002).abs() < 1e-9 && (t.black - 0.009).abs() < 1e-9);
        assert!(Thresholds::parse("white=-1").is_err());
        assert!(Thresholds::parse("white=x,black=1").is_err());
        assert!(Thresholds::parse("grey=1,black=1").is_err());
    }
}
