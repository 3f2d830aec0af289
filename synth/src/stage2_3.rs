//! Stages 2 and 3 over whole pieces: Stage 1 → R1 → R2 → smoothing → the wrist.
//!
//! Every window (480 frames, stride 240, both hands, batched across pieces) goes through the
//! three networks in turn, each followed by the guarantees ([`crate::guarantees`]); the windows
//! are then stitched with centre weighting ([`crate::window::Stitcher`]), the guarantees are
//! applied again (a weighted mean of equal values need not be bit-equal), and Stage 2.3 smooths
//! the fingertip residual over Stage 1, and Stage 3 the wrist's residual over its base, with the
//! zero-phase low-pass ([`crate::window::LowPass`]) before the guarantees are applied a last
//! time.
//!
//! Stage 2.3 is a fixed filter, not a learned SmoothNet: it costs no training time, it cannot
//! learn to move a pressing finger, and on the validation split it brought the acceleration
//! ratio into range (figures in the README).

use crate::features::FINGERING_WIDTH;
use crate::guarantees::{self, Masking};
use crate::inputs::HandInputs;
use crate::model::{Backend, Network, copies, run_batches};
use crate::window::{LEN, LowPass, Stitcher, cut, starts};
use data_schema::DataError;
use data_schema::keyboard::Keyboard;
use data_schema::units::FrameRate;
use glam::Vec3;
use onnx::ModelStore;

/// Windows run through a network at once.
pub const BATCH: usize = 16;
/// Stage 2.3's cut-off for the fingertip residual, Hz (chosen on the validation split: 3, 4
/// and 6 Hz gave the same error and acceleration ratio within 0.1 mm and 0.01).
pub const TIP_CUTOFF_HZ: f64 = 6.0;
/// Stage 3's cut-off for the wrist's residual over its base, Hz. Only the network's residual
/// is smoothed, as Stage 2.3 smooths the fingertips' residual: the base (the centroid of R2's
/// fingertips plus the region offset) carries the hand's own accelerations, and filtering the
/// whole wrist erased them (validation split: the whole wrist low-passed at 25 Hz gave an
/// acceleration ratio of 0.89, unfiltered 0.99, the residual at 3, 6 or 12 Hz 0.98; the error
/// 14.4–14.5 mm in every case).
pub const WRIST_CUTOFF_HZ: f64 = 6.0;

/// The three networks of Stages 2 and 3, a copy for each batch run side by side
/// ([`crate::model::copies`]).
pub struct Models {
    /// Where they were read from.
    pub store: ModelStore,
    copies: Vec<Networks>,
}

/// One copy of the three networks.
struct Networks {
    r1: Network,
    r2: Network,
    wrist: Network,
}

impl Models {
    /// Reads `{r1,r2,wrist}.onnx` of `dir` with their cards, on `backend`, for a context
    /// `context_width` values wide ([`crate::inputs::Music::context_width`]).
    pub fn load(
        dir: &ModelStore,
        backend: Backend,
        context_width: usize,
    ) -> Result<Models, DataError> {
        let (tips, fing, ctx) = (
            ("tips", 15),
            ("fingering", FINGERING_WIDTH),
            ("context", context_width),
        );
        let copy = || -> Result<Networks, DataError> {
            Ok(Networks {
                r1: Network::load(dir, "r1", backend, &[tips, fing], ("residual", 15))?,
                r2: Network::load(dir, "r2", backend, &[tips, fing, ctx], ("residual", 15))?,
                wrist: Network::load(
                    dir,
                    "wrist",
                    backend,
                    &[tips, fing, ctx, ("base", 3)],
                    ("residual", 3),
                )?,
            })
        };
        Ok(Models {
            store: dir.clone(),
            copies: (0..copies(backend))
                .map(|_| copy())
                .collect::<Result<_, _>>()?,
        })
    }

    /// The three networks, to list what they were trained on.
    pub fn networks(&self) -> [&Network; 3] {
        let first = &self.copies[0];
        [&first.r1, &first.r2, &first.wrist]
    }
}

/// One hand's motion after each sub-stage.
pub struct HandMotion {
    /// Stage 2.1 (R1) fingertips.
    pub r1: Vec<[Vec3; 5]>,
    /// Stage 2.2 (R2) fingertips.
    pub r2: Vec<[Vec3; 5]>,
    /// Stage 2.3: R2 smoothed.
    pub smoothed: Vec<[Vec3; 5]>,
    /// Stage 3: the wrist.
    pub wrist: Vec<Vec3>,
}

/// A window waiting in a batch: which piece and hand, and where it starts.
struct Job {
    piece: usize,
    hand: usize,
    start: usize,
}

/// Per piece and hand, the stitchers being filled.
struct Pending {
    r1: Stitcher<15>,
    r2: Stitcher<15>,
    /// The wrist's base, over which its residual is smoothed.
    wrist_base: Stitcher<3>,
    /// The network's guaranteed wrist residual over that base.
    wrist_residual: Stitcher<3>,
}

/// Runs Stages 2 and 3 on `pieces` (each `[left, right]` inputs) over `keyboard`; `done(i,
/// motion)` receives each piece as soon as its last window has run, in order.
pub fn run(
    models: &mut Models,
    pieces: &[[HandInputs; 2]],
    fps: FrameRate,
    masking: Masking,
    keyboard: &Keyboard,
    mut done: impl FnMut(usize, [HandMotion; 2]) -> Result<(), DataError>,
) -> Result<(), DataError> {
    let jobs: Vec<Job> = pieces
        .iter()
        .enumerate()
        .flat_map(|(piece, hands)| {
            (0..2).flat_map(move |hand| {
                starts(hands[hand].tips.len())
                    .into_iter()
                    .map(move |start| Job { piece, hand, start })
            })
        })
        .collect();
    let mut pending: Vec<Option<[Pending; 2]>> = pieces
        .iter()
        .map(|hands| {
            Some(std::array::from_fn(|h| {
                let n = hands[h].tips.len();
                Pending {
                    r1: Stitcher::new(n),
                    r2: Stitcher::new(n),
                    wrist_base: Stitcher::new(n),
                    wrist_residual: Stitcher::new(n),
                }
            }))
        })
        .collect();
    let mut next_done = 0;
    let batches: Vec<&[Job]> = jobs.chunks(BATCH).collect();
    run_batches(
        &mut models.copies,
        &batches,
        |networks, batch| run_batch(networks, pieces, batch, masking, keyboard),
        |b, batch, out| {
            for (job, out) in batch.iter().zip(out) {
                let p = &mut pending[job.piece].as_mut().expect("pending until done")[job.hand];
                p.r1.add(job.start, &out.r1);
                p.r2.add(job.start, &out.r2);
                p.wrist_base.add(job.start, &out.wrist_base);
                p.wrist_residual.add(job.start, &out.wrist_residual);
            }
            // Pieces whose windows are all in: every job before the next batch's first.
            let upto = jobs.get((b + 1) * BATCH).map_or(pieces.len(), |j| j.piece);
            while next_done < upto {
                let stitched = pending[next_done].take().expect("finished once");
                done(
                    next_done,
                    finish(&pieces[next_done], stitched, fps, masking, keyboard),
                )?;
                next_done += 1;
            }
            Ok(())
        },
    )?;
    Ok(())
}

/// One window's guaranteed outputs, as rows for the stitchers.
struct WindowOut {
    r1: Vec<[f32; 15]>,
    r2: Vec<[f32; 15]>,
    wrist_base: Vec<[f32; 3]>,
    wrist_residual: Vec<[f32; 3]>,
}

/// R1, R2 and the wrist network on one batch of windows, each followed by the guarantees.
fn run_batch(
    models: &mut Networks,
    pieces: &[[HandInputs; 2]],
    batch: &[Job],
    masking: Masking,
    keyboard: &Keyboard,
) -> Result<Vec<WindowOut>, DataError> {
    let n = batch.len();
    let inputs: Vec<&HandInputs> = batch.iter().map(|j| &pieces[j.piece][j.hand]).collect();
    let window = |f: &dyn Fn(&HandInputs, usize) -> Vec<f32>| -> Vec<f32> {
        batch
            .iter()
            .zip(&inputs)
            .flat_map(|(j, i)| f(i, j.start))
            .collect()
    };
    let stage1: Vec<Vec<[Vec3; 5]>> = batch
        .iter()
        .zip(&inputs)
        .map(|(j, i)| cut(&i.tips, j.start))
        .collect();
    let masks: Vec<Vec<[bool; 5]>> = batch
        .iter()
        .zip(&inputs)
        .map(|(j, i)| cut(&i.mask, j.start))
        .collect();
    let fingering = window(&|i, s| cut(&i.fingering, s).concat());
    let context = window(&|i, s| i.context.window(s));
    let flat = |tips: &[Vec<[Vec3; 5]>]| -> Vec<f32> {
        tips.iter()
            .flatten()
            .flat_map(|f| f.iter().flat_map(|p| p.to_array()))
            .collect()
    };
    let refine = |given: &[Vec<[Vec3; 5]>], residual: &[f32]| -> Vec<Vec<[Vec3; 5]>> {
        (0..n)
            .map(|w| {
                (0..LEN)
                    .map(|t| {
                        let r = &residual[(w * LEN + t) * 15..][..15];
                        let proposed = std::array::from_fn(|f| {
                            given[w][t][f] + Vec3::new(r[3 * f], r[3 * f + 1], r[3 * f + 2])
                        });
                        guarantees::tips(&stage1[w][t], &proposed, &masks[w][t], masking, keyboard)
                    })
                    .collect()
            })
            .collect()
    };
    let r1_out = models.r1.run(n, vec![flat(&stage1), fingering.clone()])?;
    let r1 = refine(&stage1, &r1_out);
    let r2_out = models
        .r2
        .run(n, vec![flat(&r1), fingering.clone(), context.clone()])?;
    let r2 = refine(&r1, &r2_out);
    let offsets: Vec<Vec<Vec3>> = batch
        .iter()
        .zip(&inputs)
        .map(|(j, i)| cut(&i.wrist_offset, j.start))
        .collect();
    let bases: Vec<Vec<Vec3>> = (0..n)
        .map(|w| {
            (0..LEN)
                .map(|t| guarantees::wrist_base(&r2[w][t], offsets[w][t]))
                .collect()
        })
        .collect();
    let base_flat: Vec<f32> = bases.iter().flatten().flat_map(|p| p.to_array()).collect();
    let wrist_out = models
        .wrist
        .run(n, vec![flat(&r2), fingering, context, base_flat])?;
    let rows = |tips: &[[Vec3; 5]]| -> Vec<[f32; 15]> {
        tips.iter()
            .map(|f| std::array::from_fn(|k| f[k / 3][k % 3]))
            .collect()
    };
    Ok((0..n)
        .map(|w| {
            let wrist_residual = (0..LEN)
                .map(|t| {
                    let r = &wrist_out[(w * LEN + t) * 3..][..3];
                    let base = bases[w][t];
                    (guarantees::wrist(base, Vec3::new(r[0], r[1], r[2])) - base).to_array()
                })
                .collect();
            WindowOut {
                r1: rows(&r1[w]),
                r2: rows(&r2[w]),
                wrist_base: bases[w].iter().map(|b| b.to_array()).collect(),
                wrist_residual,
            }
        })
        .collect())
}

/// The stitched sub-stages of one piece, guaranteed, with Stage 2.3 and the final wrist.
fn finish(
    inputs: &[HandInputs; 2],
    stitched: [Pending; 2],
    fps: FrameRate,
    masking: Masking,
    keyboard: &Keyboard,
) -> [HandMotion; 2] {
    let tip_lp = LowPass::new(TIP_CUTOFF_HZ, fps.fps());
    let wrist_lp = LowPass::new(WRIST_CUTOFF_HZ, fps.fps());
    let mut stitched = stitched.into_iter();
    std::array::from_fn(|h| {
        let p = stitched.next().expect("two hands");
        let input = &inputs[h];
        let guarantee = |rows: Vec<[f32; 15]>| -> Vec<[Vec3; 5]> {
            rows.iter()
                .enumerate()
                .map(|(t, r)| {
                    let proposed =
                        std::array::from_fn(|f| Vec3::new(r[3 * f], r[3 * f + 1], r[3 * f + 2]));
                    guarantees::tips(&input.tips[t], &proposed, &input.mask[t], masking, keyboard)
                })
                .collect()
        };
        let r1 = guarantee(p.r1.finish());
        let r2 = guarantee(p.r2.finish());
        // Stage 2.3: the residual over Stage 1, low-passed per coordinate, and (with the masking
        // on) its Y and Z faded to zero over the last frames before and the first after each
        // press, so that the masking meets it continuously instead of cutting it off.
        let fade = match masking {
            Masking::On => press_fade(&input.mask, fps),
            Masking::Off => vec![[1.0; 5]; input.mask.len()],
        };
        let residual: Vec<Vec<f32>> = (0..15)
            .map(|k| {
                let series: Vec<f32> = r2
                    .iter()
                    .zip(&input.tips)
                    .map(|(a, s)| a[k / 3][k % 3] - s[k / 3][k % 3])
                    .collect();
                let mut smooth = tip_lp.filter(&series);
                if k % 3 != 0 {
                    for (v, f) in smooth.iter_mut().zip(&fade) {
                        *v *= f[k / 3];
                    }
                }
                smooth
            })
            .collect();
        let smoothed_rows: Vec<[f32; 15]> = input
            .tips
            .iter()
            .enumerate()
            .map(|(t, s)| std::array::from_fn(|k| s[k / 3][k % 3] + residual[k][t]))
            .collect();
        let smoothed = guarantee(smoothed_rows);
        // Stage 3's smoothing: the residual low-passed, added back to its base, and clamped
        // around the base of the final (smoothed) fingertips.
        let wrist_base = p.wrist_base.finish();
        let wrist_residual = p.wrist_residual.finish();
        let axes: Vec<Vec<f32>> = (0..3)
            .map(|a| {
                let series: Vec<f32> = wrist_residual.iter().map(|r| r[a]).collect();
                let smooth = wrist_lp.filter(&series);
                smooth
                    .iter()
                    .zip(&wrist_base)
                    .map(|(r, b)| b[a] + r)
                    .collect()
            })
            .collect();
        let wrist = smoothed
            .iter()
            .enumerate()
            .map(|(t, tips)| {
                let base = guarantees::wrist_base(tips, input.wrist_offset[t]);
                let w = Vec3::new(axes[0][t], axes[1][t], axes[2][t]);
                guarantees::wrist(base, w - base)
            })
            .collect();
        HandMotion {
            r1,
            r2,
            smoothed,
            wrist,
        }
    })
}

/// Per frame and finger, how much of the Y/Z residual Stage 2.3 keeps: 0 while pressing,
/// rising smoothly to 1 over [`crate::stage1::TRANSITION_S`] away from the nearest press.
fn press_fade(mask: &[[bool; 5]], fps: FrameRate) -> Vec<[f32; 5]> {
    let ramp = (crate::stage1::TRANSITION_S * fps.fps()).round().max(1.0) as usize;
    let n = mask.len();
    let mut out = vec![[1.0f32; 5]; n];
    for f in 0..5 {
        let mut distance = vec![usize::MAX; n];
        let mut last = None;
        for t in 0..n {
            if mask[t][f] {
                last = Some(t);
            }
            if let Some(l) = last {
                distance[t] = t - l;
            }
        }
        last = None;
        for t in (0..n).rev() {
            if mask[t][f] {
                last = Some(t);
            }
            if let Some(l) = last {
                distance[t] = distance[t].min(l - t);
            }
        }
        for t in 0..n {
            let u = (distance[t] as f32 / ramp as f32).min(1.0);
            out[t][f] = u * u * (3.0 - 2.0 * u);
        }
    }
    out
}
