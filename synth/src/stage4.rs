//! Stage 4 over whole pieces: the 15 joints between Stage 3's wrist and fingertips.
//!
//! Every window (480 frames, stride 240, both hands, batched across pieces) goes through
//! Stage 4.1 (`pose.onnx`: the STGCN over the anchors, the pianist's bones and the fingering)
//! and Stage 4.2 (`pose_refine.onnx`: the same kind of network conditioned on the MIDI
//! context as well, refining 4.1's joints of the same window); both are stitched with centre
//! weighting. Stage 4.3 low-passes each joint's offset from the line between the wrist and its
//! fingertip, so the anchors' own motion keeps its accelerations and only the network's jitter
//! goes. The anchors are never the networks': Stage 4.1–4.3 hold Stage 3's wrist and fingertips
//! exactly, whatever the networks return (Stage 4.4, [`crate::hand_kept`], moves them only
//! where the hand cannot reach them, and counts it).
//!
//! Tried and dropped: fitting each finger to the pianist's bones after the smoothing (the
//! knuckle at its bone's length from the wrist, the finger the planar chain of its bones to
//! the fixed tip, distal flexion ⅔ of the middle joint's). On three test pieces it took the
//! bone-length error from 1.19 mm to 0.04 mm but moved the joints 4.2 mm from the network's,
//! raised the MPJPE against the truth from 12.8 to 14.0 mm, and broke a joint limit in 10.1 % of
//! frames instead of 0.35 %: where a tip lies beyond the finger's reach from its knuckle, the
//! gap lands on one bone and bends it past its range.

use crate::features::FINGERING_WIDTH;
use crate::inputs::HandInputs;
use crate::model::{Backend, Network, copies, run_batches};
use crate::stage2_3::HandMotion;
use crate::window::{LEN, LowPass, Stitcher, cut, starts};
use data_schema::tables::motion::Motion;
use data_schema::units::FrameRate;
use data_schema::{DataError, Finger, Hand, Joint, Segment};
use glam::Vec3;
use metrics::skeleton::{BONES, hand_bones};

/// Windows run through a network at once.
const BATCH: usize = 16;
/// Stage 4.3's cut-off for the joints' offsets from the anchors' line, Hz.
pub const POSE_CUTOFF_HZ: f64 = 6.0;

/// The 15 joints Stage 4 places, in MANO order: each finger's MCP, PIP and DIP (the order of
/// the networks' `joints` and of the windows file's `j{i}_*` columns).
pub fn pose_joints() -> [Joint; 15] {
    std::array::from_fn(|i| Joint::of(Finger::ALL[i / 3], Segment::ALL[i % 3]))
}

/// Both hands' bone lengths as the captured motion measures them ([`hand_bones`]), left first;
/// `None` without all 21 joints.
pub fn pianist_bones(captured: &Motion) -> Option<[[f32; BONES]; 2]> {
    Some([
        hand_bones(captured, Hand::Left)?,
        hand_bones(captured, Hand::Right)?,
    ])
}

/// The two networks of Stage 4 and the hand they assume when no motion gives the pianist's.
pub struct PoseModels {
    /// A copy for each batch run side by side ([`crate::model::copies`]).
    copies: Vec<PoseNetworks>,
    /// The median training pianist's bones, metres ([`metrics::skeleton::bones`] order).
    pub default_bones: [f32; BONES],
}

/// One copy of Stage 4's two networks.
struct PoseNetworks {
    pose: Network,
    refine: Network,
}

impl PoseModels {
    /// Reads `dir/{pose,pose_refine}.onnx` with their cards, on `backend`, for a context
    /// `context_width` values wide.
    pub fn load(
        dir: &onnx::ModelStore,
        backend: Backend,
        context_width: usize,
    ) -> Result<PoseModels, DataError> {
        let (anchors, bones, hand, fing, ctx) = (
            ("anchors", 18),
            ("bones", BONES),
            ("hand", 1),
            ("fingering", FINGERING_WIDTH),
            ("context", context_width),
        );
        let joints = ("joints", 45);
        let copy = || -> Result<PoseNetworks, DataError> {
            Ok(PoseNetworks {
                pose: Network::load(dir, "pose", backend, &[anchors, bones, hand, fing], joints)?,
                refine: Network::load(
                    dir,
                    "pose_refine",
                    backend,
                    &[anchors, bones, hand, fing, ctx, ("given", 45)],
                    joints,
                )?,
            })
        };
        let loaded: Vec<PoseNetworks> = (0..copies(backend))
            .map(|_| copy())
            .collect::<Result<_, _>>()?;
        let default_bones = default_bones_of(&loaded[0].pose.card, &dir.path("pose.json"))?;
        Ok(PoseModels {
            copies: loaded,
            default_bones,
        })
    }

    /// The two networks, to list what they were trained on.
    pub fn networks(&self) -> [&Network; 2] {
        [&self.copies[0].pose, &self.copies[0].refine]
    }
}

/// The hand Stage 4 gives a piece no capture measures: the `default_bones_m` of `store`'s
/// `pose.json` (the median training pianist's), which is also the hand a synthesis without a
/// capture is judged against ([`metrics::validity`]).
pub fn default_bones(store: &onnx::ModelStore) -> Result<[f32; BONES], DataError> {
    let checked = onnx::Card::read(store, "pose")?;
    let card: crate::model::Card = serde_json::from_slice(&checked.bytes)
        .map_err(|e| DataError::invalid(&checked.path, format!("not a model card: {e}")))?;
    default_bones_of(&card, &checked.path)
}

fn default_bones_of(
    card: &crate::model::Card,
    path: &std::path::Path,
) -> Result<[f32; BONES], DataError> {
    match card.default_bones_m.as_deref() {
        Some(b) if b.len() == BONES && b.iter().all(|l| l.is_finite() && *l > 0.0) => {
            Ok(std::array::from_fn(|i| b[i]))
        }
        _ => Err(DataError::invalid(
            path,
            format!("needs `default_bones_m`: {BONES} positive bone lengths in metres"),
        )),
    }
}

/// One hand's 15 joints after each sub-stage.
pub struct HandPose {
    /// Stage 4.1.
    pub first: Vec<[Vec3; 15]>,
    /// Stage 4.2.
    pub refined: Vec<[Vec3; 15]>,
    /// Stage 4.3: 4.2 smoothed relative to the anchors ([`smooth`]).
    pub smoothed: Vec<[Vec3; 15]>,
}

/// What Stage 4 reads of one piece: its inputs, Stage 3's motion and the pianist's bones, each
/// left hand first.
pub struct PoseInput<'a> {
    /// The notes' features.
    pub inputs: &'a [HandInputs; 2],
    /// Stage 3's anchors.
    pub motion: &'a [HandMotion; 2],
    /// Bone lengths, metres.
    pub bones: [[f32; BONES]; 2],
}

struct Job {
    piece: usize,
    hand: usize,
    start: usize,
}

/// Runs Stage 4 on `pieces`; returns each piece's two hands, left first.
pub fn run(
    models: &mut PoseModels,
    pieces: &[PoseInput],
    fps: FrameRate,
) -> Result<Vec<[HandPose; 2]>, DataError> {
    let jobs: Vec<Job> = pieces
        .iter()
        .enumerate()
        .flat_map(|(piece, p)| {
            (0..2).flat_map(move |hand| {
                starts(p.motion[hand].wrist.len())
                    .into_iter()
                    .map(move |start| Job { piece, hand, start })
            })
        })
        .collect();
    let mut stitched: Vec<[(Stitcher<45>, Stitcher<45>); 2]> = pieces
        .iter()
        .map(|p| {
            std::array::from_fn(|h| {
                let n = p.motion[h].wrist.len();
                (Stitcher::new(n), Stitcher::new(n))
            })
        })
        .collect();
    let batches: Vec<&[Job]> = jobs.chunks(BATCH).collect();
    run_batches(
        &mut models.copies,
        &batches,
        |networks, batch| run_batch(networks, pieces, batch),
        |_, batch, (first, refined)| {
            for (w, job) in batch.iter().enumerate() {
                let rows = |values: &[f32]| -> Vec<[f32; 45]> {
                    (0..LEN)
                        .map(|t| std::array::from_fn(|k| values[(w * LEN + t) * 45 + k]))
                        .collect()
                };
                let s = &mut stitched[job.piece][job.hand];
                s.0.add(job.start, &rows(&first));
                s.1.add(job.start, &rows(&refined));
            }
            Ok(())
        },
    )?;
    let lp = LowPass::new(POSE_CUTOFF_HZ, fps.fps());
    Ok(stitched
        .into_iter()
        .zip(pieces)
        .map(|(hands, p)| {
            let mut hands = hands.into_iter();
            std::array::from_fn(|h| {
                let (first, refined) = hands.next().expect("two hands");
                let joints = |rows: Vec<[f32; 45]>| -> Vec<[Vec3; 15]> {
                    rows.iter()
                        .map(|r| {
                            std::array::from_fn(|j| Vec3::new(r[3 * j], r[3 * j + 1], r[3 * j + 2]))
                        })
                        .collect()
                };
                let refined = joints(refined.finish());
                let m = &p.motion[h];
                let smoothed = smooth(&refined, &m.wrist, &m.smoothed, &p.bones[h], &lp);
                HandPose {
                    first: joints(first.finish()),
                    refined,
                    smoothed,
                }
            })
        })
        .collect())
}

/// Where each of a finger's joints sits along the line from the wrist to its tip, as a share
/// of the finger's length in `bones` (knuckle, middle, distal joint), for the five fingers.
fn chain_shares(bones: &[f32; BONES]) -> [[f32; 3]; 5] {
    std::array::from_fn(|f| {
        let b = &bones[4 * f..4 * f + 4];
        let total = b.iter().sum::<f32>().max(f32::EPSILON);
        [
            b[0] / total,
            (b[0] + b[1]) / total,
            (b[0] + b[1] + b[2]) / total,
        ]
    })
}

/// Stage 4.3: each joint's offset from its place on the line between the two anchors it hangs
/// between (the wrist and its finger's tip, at its share of the finger's length), low-passed,
/// added back to that place. The anchors' own motion, a tip stopping on its key while the wrist
/// travels, reaches each joint unfiltered in proportion to how near it is; only the network's
/// jitter goes. (Low-passing relative to the wrist alone, as first shipped, moved the distal
/// joint against its fixed tip and bent fingers past their range: 1.27 % of frames against
/// 4.2's 0.30 % on the test split.)
fn smooth(
    joints: &[[Vec3; 15]],
    wrist: &[Vec3],
    tips: &[[Vec3; 5]],
    bones: &[f32; BONES],
    lp: &LowPass,
) -> Vec<[Vec3; 15]> {
    let shares = chain_shares(bones);
    let on_line = |t: usize, j: usize| wrist[t].lerp(tips[t][j / 3], shares[j / 3][j % 3]);
    let series: Vec<Vec<f32>> = (0..45)
        .map(|k| {
            let offsets: Vec<f32> = (0..joints.len())
                .map(|t| (joints[t][k / 3] - on_line(t, k / 3))[k % 3])
                .collect();
            lp.filter(&offsets)
        })
        .collect();
    (0..joints.len())
        .map(|t| {
            std::array::from_fn(|j| {
                on_line(t, j)
                    + Vec3::new(series[3 * j][t], series[3 * j + 1][t], series[3 * j + 2][t])
            })
        })
        .collect()
}

/// Stage 4.1 and 4.2 on one batch of windows: their outputs, `batch × 480 × 45` each.
fn run_batch(
    models: &mut PoseNetworks,
    pieces: &[PoseInput],
    batch: &[Job],
) -> Result<(Vec<f32>, Vec<f32>), DataError> {
    let n = batch.len();
    let window = |f: &dyn Fn(&PoseInput, usize, usize) -> Vec<f32>| -> Vec<f32> {
        batch
            .iter()
            .flat_map(|j| f(&pieces[j.piece], j.hand, j.start))
            .collect()
    };
    let anchors = window(&|p, h, s| {
        let m = &p.motion[h];
        let wrist = cut(&m.wrist, s);
        let tips = cut(&m.smoothed, s);
        wrist
            .iter()
            .zip(&tips)
            .flat_map(|(w, t)| std::iter::once(*w).chain(t.iter().copied()))
            .flat_map(|v| v.to_array())
            .collect()
    });
    let bones = window(&|p, h, _| p.bones[h].repeat(LEN));
    let hand = window(&|_, h, _| {
        let sign = match Hand::BOTH[h] {
            Hand::Left => -1.0,
            Hand::Right => 1.0,
        };
        vec![sign; LEN]
    });
    let fingering = window(&|p, h, s| cut(&p.inputs[h].fingering, s).concat());
    let context = window(&|p, h, s| p.inputs[h].context.window(s));
    let first = models.pose.run(
        n,
        vec![
            anchors.clone(),
            bones.clone(),
            hand.clone(),
            fingering.clone(),
        ],
    )?;
    let refined = models.refine.run(
        n,
        vec![anchors, bones, hand, fingering, context, first.clone()],
    )?;
    Ok((first, refined))
}

/// One hand's 21 joints per frame, in MANO order: Stage 3's wrist and fingertips exactly,
/// `pose`'s joints between.
pub fn full_frames(anchors: &HandMotion, pose: &[[Vec3; 15]]) -> Vec<[Vec3; Joint::COUNT]> {
    let placed = pose_joints();
    pose.iter()
        .enumerate()
        .map(|(t, joints)| {
            let mut frame = [Vec3::ZERO; Joint::COUNT];
            frame[Joint::WRIST.index()] = anchors.wrist[t];
            for (f, tip) in Joint::fingertips().into_iter().enumerate() {
                frame[tip.index()] = anchors.smoothed[t][f];
            }
            for (j, p) in placed.iter().zip(joints) {
                frame[j.index()] = *p;
            }
            frame
        })
        .collect()
}

/// Both hands' frames ([`full_frames`]) as a 21-joint motion.
pub fn motion_of(frames: [&[[Vec3; Joint::COUNT]]; 2]) -> Motion {
    let [left, right] = frames.map(|f| f.iter().flatten().copied().collect::<Vec<Vec3>>());
    Motion::new(Joint::all().collect(), left, right).expect("21 joints per frame")
}

/// How far Stage 4.3's smoothing moved the joints from Stage 4.2, summed over pieces.
#[derive(Clone, Copy, Debug, Default)]
pub struct SmoothingChange {
    sum_m: f64,
    joints: u64,
}

impl SmoothingChange {
    /// Adds one piece's hands.
    pub fn add(&mut self, hands: &[HandPose; 2]) {
        for h in hands {
            for (p, q) in h.refined.iter().flatten().zip(h.smoothed.iter().flatten()) {
                self.sum_m += f64::from(p.distance(*q));
                self.joints += 1;
            }
        }
    }

    /// The mean distance a joint moved, mm.
    pub fn mean_mm(&self) -> f64 {
        1000.0 * self.sum_m / self.joints.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pose_joints_are_every_joint_but_the_wrist_and_the_tips_in_mano_order() {
        let idx: Vec<usize> = pose_joints().iter().map(|j| j.index()).collect();
        let expected: Vec<usize> = (1..=20).filter(|i| i % 4 != 0).collect();
        assert_eq!(idx, expected);
    }

    /// A hand of straight fingers along X: bones of 1 cm each, so the joints lie on the
    /// wrist–tip line at shares ¼, ½, ¾.
    fn straight_hand(wrist: Vec3, tip_shift: Vec3) -> ([Vec3; 15], [Vec3; 5]) {
        let tips =
            std::array::from_fn(|f| wrist + Vec3::new(0.04, 0.02 * f as f32, 0.0) + tip_shift);
        let joints = std::array::from_fn(|j| wrist.lerp(tips[j / 3], (j % 3 + 1) as f32 / 4.0));
        (joints, tips)
    }

    #[test]
    fn smoothing_passes_the_anchors_own_motion_through() {
        let lp = LowPass::new(POSE_CUTOFF_HZ, 59.94);
        // The wrist jumps 5 cm at frame 50 and the tips jump 2 cm down at frame 70: joints
        // that stay on their fingers' lines follow both steps exactly, unfiltered.
        let frames: Vec<_> = (0..100)
            .map(|t| {
                let wrist = Vec3::new(0.0, if t < 50 { 0.0 } else { 0.05 }, 0.1);
                let press = Vec3::new(0.0, 0.0, if t < 70 { 0.0 } else { -0.02 });
                let (joints, tips) = straight_hand(wrist, press);
                (wrist, tips, joints)
            })
            .collect();
        let wrist: Vec<Vec3> = frames.iter().map(|f| f.0).collect();
        let tips: Vec<[Vec3; 5]> = frames.iter().map(|f| f.1).collect();
        let joints: Vec<[Vec3; 15]> = frames.iter().map(|f| f.2).collect();
        let out = smooth(&joints, &wrist, &tips, &[0.01; BONES], &lp);
        for (a, b) in out.iter().zip(&joints) {
            for (p, q) in a.iter().zip(b) {
                assert!(p.distance(*q) < 1e-6, "{p} vs {q}");
            }
        }
    }

    #[test]
    fn smoothing_removes_a_networks_jitter_around_the_anchors() {
        let lp = LowPass::new(POSE_CUTOFF_HZ, 59.94);
        let wrist = vec![Vec3::new(0.0, 0.0, 0.1); 200];
        let (still, tip) = straight_hand(wrist[0], Vec3::ZERO);
        // Every joint 1 mm off its place, alternating frame by frame (30 Hz).
        let jitter = |t: usize| Vec3::Z * if t.is_multiple_of(2) { 0.001 } else { -0.001 };
        let joints: Vec<[Vec3; 15]> = (0..200).map(|t| still.map(|j| j + jitter(t))).collect();
        let out = smooth(&joints, &wrist, &vec![tip; 200], &[0.01; BONES], &lp);
        for frame in &out[20..180] {
            for (p, q) in frame.iter().zip(&still) {
                assert!(p.distance(*q) < 1e-4, "{p} vs {q}");
            }
        }
    }
}
