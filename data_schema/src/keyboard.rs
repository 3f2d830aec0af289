//! The keyboard as geometry: each key's top-surface outline in XY, its rest height and travel.
//!
//! [`Keyboard::standard`] builds the 88 keys from the dimensions of the FürElise piano, measured
//! on the release's own key meshes (`piano_meshes/`): white keys 22.9 mm wide on a 23.64 mm
//! pitch, 155 mm long; black keys 11.4 mm wide, 104 mm long, their tops 10 mm above the white
//! tops. [`crate::mesh::PianoMesh::keyboard`] builds the same structure from a folder of key
//! meshes, so a real piano's geometry can replace it, and `tipiano piano compare standard DIR`
//! shows how far one is from the other.
//!
//! Origin (see also the crate docs): FürElise's piano frame, so that its data and ours share
//! coordinates. `x` grows towards the pianist from 7.5 mm in front of the keys' back ends
//! ([`layout::BACK_X`]); `y = 0` is 1.2 mm below the low edge of A0 ([`layout::A0_LOW_Y`]);
//! `z = 0` on the white key tops. Every black key is centred on the gap between the two white
//! keys it sits between.
//!
//! Key outlines are closed polygons that never touch: a 0.74 mm gap separates white keys, and
//! the notch cut into a white key for a black key is 0.5 mm wider (and longer) than the black
//! key on every side. So each point of the playing surface lies in exactly one key, or in a gap.

use crate::key::Key;
use glam::Vec2;

/// Standard key dimensions and places in metres: the FürElise piano's.
pub mod layout {
    /// Width of a white key's top.
    pub const WHITE_WIDTH: f32 = 0.0229;
    /// Distance from one white key to the next: A0 to C8 spans 51 pitches and a width.
    pub const WHITE_PITCH: f32 = 0.02364;
    /// Gap between neighbouring white keys.
    pub const WHITE_GAP: f32 = WHITE_PITCH - WHITE_WIDTH;
    /// Where the low edge of A0's top lies along Y.
    pub const A0_LOW_Y: f32 = 0.0012;
    /// Where every key's top begins at the back.
    pub const BACK_X: f32 = -0.0075;
    /// Length of a white key's top, front to back.
    pub const WHITE_LENGTH: f32 = 0.155;
    /// The front edge of the white keys.
    pub const WHITE_FRONT_X: f32 = BACK_X + WHITE_LENGTH;
    /// Depth of a white key's body below its top (the mesh's bottom face).
    pub const WHITE_BODY_DEPTH: f32 = 0.0225;
    /// How far a white key goes down when fully pressed.
    pub const WHITE_TRAVEL: f32 = 0.010;
    /// Width of a black key's top.
    pub const BLACK_WIDTH: f32 = 0.0114;
    /// Length of a black key's top, from the back end of the keys.
    pub const BLACK_LENGTH: f32 = 0.104;
    /// The front edge of the black keys.
    pub const BLACK_FRONT_X: f32 = BACK_X + BLACK_LENGTH;
    /// Height of a black key's top above the white key tops.
    pub const BLACK_TOP: f32 = 0.010;
    /// Height of a black key's body (its mesh spans `BLACK_TOP - BLACK_BODY_HEIGHT ..= BLACK_TOP`).
    pub const BLACK_BODY_HEIGHT: f32 = 0.018;
    /// How far a black key goes down when fully pressed.
    pub const BLACK_TRAVEL: f32 = 0.008;
    /// Clearance between a black key and the notch cut for it in a white key, on each side.
    pub const NOTCH_CLEARANCE: f32 = 0.0005;
    /// Number of white keys.
    pub const WHITE_KEYS: usize = 52;
}

use layout::*;

/// A simple polygon in the XY plane, counter-clockwise seen from above (+Z).
#[derive(Clone, Debug, PartialEq)]
pub struct Outline {
    points: Vec<Vec2>,
}

/// How close to an edge a point counts as on it (metres): float noise, not geometry.
const ON_EDGE: f32 = 1e-7;

impl Outline {
    /// A polygon through `points` (at least three, not all on a line). Clockwise input is
    /// reversed, so the stored order is always counter-clockwise.
    pub fn new(mut points: Vec<Vec2>) -> Option<Outline> {
        if points.len() < 3 || points.iter().any(|p| !p.is_finite()) {
            return None;
        }
        let area = signed_area(&points);
        if area.abs() < 1e-12 {
            return None;
        }
        if area < 0.0 {
            points.reverse();
        }
        Some(Outline { points })
    }

    /// The corners, counter-clockwise.
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// The edges as (start, end) pairs, counter-clockwise.
    pub fn edges(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        self.points
            .iter()
            .zip(self.points.iter().cycle().skip(1))
            .map(|(&a, &b)| (a, b))
    }

    /// Area in square metres.
    pub fn area(&self) -> f32 {
        signed_area(&self.points)
    }

    /// Lower and upper corners of the bounding box.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let min = self
            .points
            .iter()
            .copied()
            .reduce(Vec2::min)
            .unwrap_or(Vec2::ZERO);
        let max = self
            .points
            .iter()
            .copied()
            .reduce(Vec2::max)
            .unwrap_or(Vec2::ZERO);
        (min, max)
    }

    /// How far `p` is from the outline: 0 inside or on it, else the distance to the nearest edge.
    pub fn distance(&self, p: Vec2) -> f32 {
        if self.contains(p) {
            return 0.0;
        }
        self.edges()
            .map(|(a, b)| distance_to_segment(p, a, b))
            .fold(f32::INFINITY, f32::min)
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: Vec2) -> bool {
        let (min, max) = self.bounds();
        if p.cmplt(min - ON_EDGE).any() || p.cmpgt(max + ON_EDGE).any() {
            return false;
        }
        let mut inside = false;
        for (a, b) in self.edges() {
            if distance_to_segment(p, a, b) <= ON_EDGE {
                return true;
            }
            // Crossing number: does the edge cross the horizontal ray from p towards +X?
            if (a.y > p.y) != (b.y > p.y) {
                let x_cross = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x_cross > p.x {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

fn signed_area(points: &[Vec2]) -> f32 {
    let n = points.len();
    (0..n)
        .map(|i| points[i].perp_dot(points[(i + 1) % n]))
        .sum::<f32>()
        / 2.0
}

fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + t * ab)
}

/// The geometry of one key.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyShape {
    /// Which key.
    pub key: Key,
    /// Top-surface outline in XY.
    pub outline: Outline,
    /// Height of the top surface at rest.
    pub top_z: f32,
    /// Height of the key body's bottom face (for meshes; not the pressed depth).
    pub bottom_z: f32,
    /// How far the top goes down when the key is fully pressed.
    pub travel: f32,
}

impl KeyShape {
    /// Height of the top surface when the key is fully pressed.
    pub fn pressed_z(&self) -> f32 {
        self.top_z - self.travel
    }

    /// The centre line of the key along Y: the middle of the top's Y extent.
    pub fn centre_y(&self) -> f32 {
        let (min, max) = self.outline.bounds();
        (min.y + max.y) / 2.0
    }
}

/// Standard travel of a key of this colour.
pub fn standard_travel(key: Key) -> f32 {
    if key.is_black() {
        BLACK_TRAVEL
    } else {
        WHITE_TRAVEL
    }
}

/// The 88 keys, indexed by [`Key`].
#[derive(Clone, Debug, PartialEq)]
pub struct Keyboard {
    keys: Vec<KeyShape>,
}

impl Keyboard {
    /// The keyboard from standard dimensions.
    pub fn standard() -> Keyboard {
        Keyboard {
            keys: Key::all().map(standard_shape).collect(),
        }
    }

    /// A keyboard from 88 shapes; `None` unless there is exactly one shape for each key, in
    /// order.
    pub fn from_shapes(keys: Vec<KeyShape>) -> Option<Keyboard> {
        let in_order =
            keys.len() == Key::COUNT && keys.iter().zip(Key::all()).all(|(s, k)| s.key == k);
        in_order.then_some(Keyboard { keys })
    }

    /// The shape of `key`.
    pub fn key(&self, key: Key) -> &KeyShape {
        &self.keys[key.index()]
    }

    /// All 88 shapes, low to high.
    pub fn keys(&self) -> &[KeyShape] {
        &self.keys
    }

    /// The key whose top outline contains `p`, or `None` over a gap or off the keyboard.
    /// Looks at every key: the reference answer. The metrics crate answers the same question
    /// for millions of points with a BVH over the meshes.
    pub fn key_at(&self, p: Vec2) -> Option<Key> {
        self.keys
            .iter()
            .find(|s| s.outline.contains(p))
            .map(|s| s.key)
    }
}

/// How one key differs between two keyboards (the second minus the first), metres: its top
/// outline's extent front to back and along the keyboard, its centre line, its rest height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyDifference {
    /// The key.
    pub key: Key,
    /// Of the back end of its top (`x` minimum).
    pub x_min: f32,
    /// Of the front end (`x` maximum).
    pub x_max: f32,
    /// Of the low edge along the keyboard (`y` minimum).
    pub y_min: f32,
    /// Of the high edge (`y` maximum).
    pub y_max: f32,
    /// Of the centre line.
    pub centre_y: f32,
    /// Of the rest height (both keyboards with their white tops at `z = 0`).
    pub top_z: f32,
}

impl KeyDifference {
    /// The largest of the differences, in absolute value.
    pub fn largest(&self) -> f32 {
        [
            self.x_min,
            self.x_max,
            self.y_min,
            self.y_max,
            self.centre_y,
            self.top_z,
        ]
        .iter()
        .fold(0.0, |m, d| m.max(d.abs()))
    }
}

impl Keyboard {
    /// Key by key, how `other` differs from this keyboard.
    pub fn compare(&self, other: &Keyboard) -> Vec<KeyDifference> {
        self.keys
            .iter()
            .zip(&other.keys)
            .map(|(a, b)| {
                let ((a_min, a_max), (b_min, b_max)) = (a.outline.bounds(), b.outline.bounds());
                KeyDifference {
                    key: a.key,
                    x_min: b_min.x - a_min.x,
                    x_max: b_max.x - a_max.x,
                    y_min: b_min.y - a_min.y,
                    y_max: b_max.y - a_max.y,
                    centre_y: b.centre_y() - a.centre_y(),
                    top_z: b.top_z - a.top_z,
                }
            })
            .collect()
    }
}

/// Y of the low edge of white key `white_index`'s top.
fn white_low(white_index: usize) -> f32 {
    A0_LOW_Y + white_index as f32 * WHITE_PITCH
}

/// Y of the centre of the gap above white key `white_index`.
fn gap_above(white_index: usize) -> f32 {
    white_low(white_index) + WHITE_WIDTH + WHITE_GAP / 2.0
}

fn standard_shape(key: Key) -> KeyShape {
    match key.white_index() {
        None => {
            // A black key sits on the gap above the white key just below it.
            let below = key
                .down()
                .and_then(Key::white_index)
                .expect("a black key always has a white key below");
            let c = gap_above(below);
            let (y0, y1) = (c - BLACK_WIDTH / 2.0, c + BLACK_WIDTH / 2.0);
            let outline = vec![
                Vec2::new(BLACK_FRONT_X, y0),
                Vec2::new(BLACK_FRONT_X, y1),
                Vec2::new(BACK_X, y1),
                Vec2::new(BACK_X, y0),
            ];
            KeyShape {
                key,
                outline: Outline::new(outline).expect("a rectangle"),
                top_z: BLACK_TOP,
                bottom_z: BLACK_TOP - BLACK_BODY_HEIGHT,
                travel: BLACK_TRAVEL,
            }
        }
        Some(w) => {
            let y0 = white_low(w);
            let y1 = y0 + WHITE_WIDTH;
            let notch_x = BLACK_FRONT_X + NOTCH_CLEARANCE;
            let notch_edge =
                |gap_y: f32, side: f32| gap_y + side * (BLACK_WIDTH / 2.0 + NOTCH_CLEARANCE);
            // Counter-clockwise from the front-low corner: front edge, high side, back, low side.
            let mut outline = vec![Vec2::new(WHITE_FRONT_X, y0), Vec2::new(WHITE_FRONT_X, y1)];
            if key.up().is_some_and(Key::is_black) {
                let y = notch_edge(gap_above(w), -1.0);
                outline.extend([
                    Vec2::new(notch_x, y1),
                    Vec2::new(notch_x, y),
                    Vec2::new(BACK_X, y),
                ]);
            } else {
                outline.push(Vec2::new(BACK_X, y1));
            }
            if key.down().is_some_and(Key::is_black) {
                let y = notch_edge(white_low(w) - WHITE_GAP / 2.0, 1.0);
                outline.extend([
                    Vec2::new(BACK_X, y),
                    Vec2::new(notch_x, y),
                    Vec2::new(notch_x, y0),
                ]);
            } else {
                outline.push(Vec2::new(BACK_X, y0));
            }
            KeyShape {
                key,
                outline: Outline::new(outline).expect("a notched rectangle"),
                top_z: 0.0,
                bottom_z: -WHITE_BODY_DEPTH,
                travel: WHITE_TRAVEL,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(name: &str) -> Key {
        name.parse().unwrap()
    }

    fn width(shape: &KeyShape) -> f32 {
        let (min, max) = shape.outline.bounds();
        max.y - min.y
    }

    fn length(shape: &KeyShape) -> f32 {
        let (min, max) = shape.outline.bounds();
        max.x - min.x
    }

    #[test]
    fn keys_have_standard_widths_lengths_and_heights() {
        let kb = Keyboard::standard();
        for shape in kb.keys() {
            if shape.key.is_black() {
                assert!((width(shape) - 0.0114).abs() < 1e-6, "{}", shape.key);
                assert!((length(shape) - 0.104).abs() < 1e-6, "{}", shape.key);
                assert!((shape.top_z - 0.010).abs() < 1e-7);
                assert!((shape.pressed_z() - 0.002).abs() < 1e-7);
            } else {
                assert!((width(shape) - 0.0229).abs() < 1e-6, "{}", shape.key);
                assert!((length(shape) - 0.155).abs() < 1e-6, "{}", shape.key);
                assert_eq!(shape.top_z, 0.0);
                assert!((shape.pressed_z() + 0.010).abs() < 1e-7);
            }
        }
        // FürElise's piano: A0 from 1.2 mm, C8 ending at 1229.8 mm; every key from x = −7.5 mm.
        let (min, _) = kb.key(Key::A0).outline.bounds();
        assert!((min - Vec2::new(-0.0075, 0.0012)).abs().max_element() < 1e-6);
        let (_, max) = kb.key(Key::C8).outline.bounds();
        assert!((max.y - 1.2298).abs() < 1e-4, "{}", max.y);
        assert!((max.x - 0.1475).abs() < 1e-6);
    }

    #[test]
    fn white_keys_are_notched_only_where_black_keys_sit() {
        let kb = Keyboard::standard();
        let corners = |name: &str| kb.key(key(name)).outline.points().len();
        // No black neighbour: a plain rectangle. One: six corners. Two: eight.
        assert_eq!(corners("C8"), 4);
        assert_eq!(corners("C4"), 6);
        assert_eq!(corners("E4"), 6);
        assert_eq!(corners("A0"), 6);
        assert_eq!(corners("B0"), 6);
        assert_eq!(corners("D4"), 8);
        assert_eq!(corners("G4"), 8);
        // D4 is 22.9 mm wide at the front but only 11.2 mm wide between C#4 and D#4.
        let d4 = &kb.key(key("D4")).outline;
        let y_mid = kb.key(key("D4")).centre_y();
        assert!(d4.contains(Vec2::new(0.05, y_mid)));
        assert!(!d4.contains(Vec2::new(0.05, y_mid - 0.0070)));
        assert!(d4.contains(Vec2::new(0.12, y_mid - 0.0110)));
    }

    #[test]
    fn points_find_their_key_or_a_gap() {
        let kb = Keyboard::standard();
        let c4 = kb.key(Key::C4);
        let cs4 = kb.key(key("C#4"));
        // Front of C4: C4. Over C#4: C#4. In C4's notch beside C#4: C#4 or nothing, never C4.
        assert_eq!(kb.key_at(Vec2::new(0.13, c4.centre_y())), Some(Key::C4));
        assert_eq!(kb.key_at(Vec2::new(0.05, cs4.centre_y())), Some(key("C#4")));
        let in_notch = Vec2::new(0.05, cs4.centre_y() - 0.0060);
        assert_eq!(
            kb.key_at(in_notch),
            None,
            "clearance between C#4 and C4's notch wall"
        );
        // The 0.74 mm gap between E4 and F4, front part: no key.
        let (_, e4_max) = kb.key(key("E4")).outline.bounds();
        assert_eq!(kb.key_at(Vec2::new(0.13, e4_max.y + 0.0005)), None);
        // Off the keyboard in front, behind, below A0, above C8.
        assert_eq!(kb.key_at(Vec2::new(0.16, 0.5)), None);
        assert_eq!(kb.key_at(Vec2::new(-0.008, 0.5)), None);
        assert_eq!(kb.key_at(Vec2::new(0.1, -0.001)), None);
        assert_eq!(kb.key_at(Vec2::new(0.1, 1.2302)), None);
    }

    #[test]
    fn no_point_of_the_keyboard_is_in_two_keys() {
        let kb = Keyboard::standard();
        let (mut in_key, mut in_gap) = (0, 0);
        // A 0.5 mm grid over the whole keyboard and a margin around it (0.75 M points); many
        // key edges lie exactly on it.
        for ix in -17..=297 {
            for iy in -2..=2462 {
                let p = Vec2::new(ix as f32 * 0.0005, iy as f32 * 0.0005);
                match kb.keys().iter().filter(|s| s.outline.contains(p)).count() {
                    0 => in_gap += 1,
                    1 => in_key += 1,
                    n => panic!("{p} lies in {n} keys"),
                }
            }
        }
        assert!(in_key > in_gap, "{in_key} in keys, {in_gap} in gaps");
    }

    /// Whether segments `a0–a1` and `b0–b1` share any point (touching counts).
    fn segments_meet(a0: Vec2, a1: Vec2, b0: Vec2, b1: Vec2) -> bool {
        let side = |p: Vec2, q: Vec2, r: Vec2| (q - p).perp_dot(r - p);
        let (d1, d2) = (side(b0, b1, a0), side(b0, b1, a1));
        let (d3, d4) = (side(a0, a1, b0), side(a0, a1, b1));
        if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
            return true;
        }
        let on = |p: Vec2, q: Vec2, r: Vec2| distance_to_segment(r, p, q) <= ON_EDGE;
        on(b0, b1, a0) || on(b0, b1, a1) || on(a0, a1, b0) || on(a0, a1, b1)
    }

    #[test]
    fn no_two_key_tops_overlap_or_touch() {
        let kb = Keyboard::standard();
        for (i, a) in kb.keys().iter().enumerate() {
            for b in &kb.keys()[i + 1..] {
                for (a0, a1) in a.outline.edges() {
                    for (b0, b1) in b.outline.edges() {
                        assert!(
                            !segments_meet(a0, a1, b0, b1),
                            "{} and {} touch",
                            a.key,
                            b.key
                        );
                    }
                }
                // No edge crossings, so overlap would mean one outline inside the other.
                assert!(
                    !a.outline.contains(b.outline.points()[0])
                        && !b.outline.contains(a.outline.points()[0])
                );
            }
        }
    }

    #[test]
    fn outlines_are_counter_clockwise_and_reject_degenerate_input() {
        let square = vec![
            Vec2::ZERO,
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
        ];
        let outline = Outline::new(square).unwrap();
        assert!(outline.area() > 0.0);
        assert!(
            outline.contains(Vec2::new(1.0, 0.5)),
            "boundary belongs to the polygon"
        );
        assert!(Outline::new(vec![Vec2::ZERO, Vec2::X, Vec2::new(2.0, 0.0)]).is_none());
        assert!(Outline::new(vec![Vec2::ZERO, Vec2::X, Vec2::new(f32::NAN, 1.0)]).is_none());
    }
}
