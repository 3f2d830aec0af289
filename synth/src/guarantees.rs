//! The cascade's geometric guarantees, applied in Rust after every network whatever its
//! weights (the paper's Stage 2 and 3): a refined fingertip stays within [`TIP_LIMIT`] of
//! Stage 1 on each axis, a pressing fingertip's Y and Z are exactly Stage 1's and its X moves
//! only along its key (hard masking: the key it presses stays pressed, under the same finger;
//! the paper holds Y and Z, and a front–back move of up to 80 mm could take a tip off the end
//! of a black key), a fingertip that presses nothing
//! stays out of the keys (never below the rest surface of the key under it: a finger that
//! plays no note presses no key), and the wrist stays within [`WRIST_LIMIT`] of its base on
//! each axis.

use data_schema::keyboard::Keyboard;
use glam::Vec3;

/// How far a refined fingertip may move from Stage 1, per axis, metres.
pub const TIP_LIMIT: f32 = 0.080;
/// How far the wrist may move from its base, per axis, metres.
pub const WRIST_LIMIT: f32 = 0.050;

/// Whether pressing fingertips keep Stage 1's Y and Z: always, but for the ablation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Masking {
    /// Y and Z held while pressing (the cascade).
    On,
    /// Not held (`--no-masking`: the paper's ablation row). The clamp still applies.
    Off,
}

/// `proposed` fingertips of one frame brought within the guarantees relative to `stage1`.
pub fn tips(
    stage1: &[Vec3; 5],
    proposed: &[Vec3; 5],
    pressing: &[bool; 5],
    masking: Masking,
    keyboard: &Keyboard,
) -> [Vec3; 5] {
    std::array::from_fn(|f| {
        let delta =
            (proposed[f] - stage1[f]).clamp(Vec3::splat(-TIP_LIMIT), Vec3::splat(TIP_LIMIT));
        if pressing[f] {
            return match masking {
                Masking::On => {
                    // Front–back along the key, never off it: Stage 1 put the tip on its key.
                    let moved = stage1[f] + Vec3::new(delta.x, 0.0, 0.0);
                    let key = keyboard.key_at(stage1[f].truncate());
                    if keyboard.key_at(moved.truncate()) == key {
                        moved
                    } else {
                        stage1[f]
                    }
                }
                Masking::Off => stage1[f] + delta,
            };
        }
        let mut p = stage1[f] + delta;
        if let Some(key) = keyboard.key_at(p.truncate()) {
            // Raising a free tip to the key's surface stays within the clamp: Stage 1 never
            // puts a free tip below it.
            p.z =
                p.z.max(keyboard.key(key).top_z.min(stage1[f].z + TIP_LIMIT));
        }
        p
    })
}

/// The wrist: `base` plus the residual clamped to [`WRIST_LIMIT`] per axis.
pub fn wrist(base: Vec3, residual: Vec3) -> Vec3 {
    base + residual.clamp(Vec3::splat(-WRIST_LIMIT), Vec3::splat(WRIST_LIMIT))
}

/// The wrist's base: the centroid of the fingertips plus the prior's region offset.
pub fn wrist_base(tips: &[Vec3; 5], offset: Vec3) -> Vec3 {
    tips.iter().copied().sum::<Vec3>() / 5.0 + offset
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pressing_tip_keeps_stage_1s_y_and_z_and_every_tip_stays_within_80_mm() {
        let keyboard = Keyboard::standard();
        let s1 = [Vec3::new(0.1, 0.5, -0.005); 5];
        let wild = [Vec3::new(0.3, 0.2, 0.1); 5];
        let pressing = [true, false, true, false, false];
        let out = tips(&s1, &wild, &pressing, Masking::On, &keyboard);
        for f in 0..5 {
            let d = out[f] - s1[f];
            if pressing[f] {
                assert_eq!((out[f].y, out[f].z), (s1[f].y, s1[f].z));
                assert_eq!(
                    keyboard.key_at(out[f].truncate()),
                    keyboard.key_at(s1[f].truncate()),
                    "still on its key"
                );
            } else {
                assert!((d.x - TIP_LIMIT).abs() < 1e-6, "{d}");
                assert!((d.y + TIP_LIMIT).abs() < 1e-6 && (d.z - TIP_LIMIT).abs() < 1e-6);
            }
        }
        let unmasked = tips(&s1, &wild, &pressing, Masking::Off, &keyboard);
        assert!((unmasked[0].z - s1[0].z - TIP_LIMIT).abs() < 1e-6);
        // Small residuals pass through unchanged.
        let near = [Vec3::new(0.11, 0.49, 0.003); 5];
        let kept = tips(&s1, &near, &[false; 5], Masking::On, &keyboard);
        assert!(kept[0].distance(near[0]) < 1e-7);
    }

    #[test]
    fn a_free_tip_pushed_into_a_key_is_lifted_to_its_surface_and_a_pressing_one_is_not() {
        let keyboard = Keyboard::standard();
        let c4 = data_schema::Key::new(39).unwrap();
        let cs4 = data_schema::Key::new(40).unwrap();
        let on = |key: data_schema::Key, x: f32| {
            let s = keyboard.key(key);
            Vec3::new(x, s.centre_y(), s.top_z + 0.014)
        };
        // Over the front of C4 (white) and over C#4 (black), both pushed 10 mm into the key.
        let s1 = [
            on(c4, 0.13),
            on(cs4, 0.06),
            on(c4, 0.13),
            on(c4, 0.13),
            on(c4, 0.13),
        ];
        let down = s1.map(|p| p - Vec3::new(0.0, 0.0, 0.024));
        let out = tips(
            &s1,
            &down,
            &[false, false, true, false, false],
            Masking::On,
            &keyboard,
        );
        assert_eq!(out[0].z, keyboard.key(c4).top_z);
        assert_eq!(out[1].z, keyboard.key(cs4).top_z);
        assert_eq!(out[2], s1[2], "a pressing tip keeps Stage 1's Y and Z");
    }

    #[test]
    fn the_wrist_stays_within_50_mm_of_its_base() {
        let base = wrist_base(&[Vec3::new(0.1, 0.5, 0.0); 5], Vec3::new(0.08, 0.0, 0.06));
        assert!(base.distance(Vec3::new(0.18, 0.5, 0.06)) < 1e-6);
        let w = wrist(base, Vec3::new(1.0, -0.01, -1.0));
        assert!((w - base - Vec3::new(0.05, -0.01, -0.05)).length() < 1e-6);
    }
}
