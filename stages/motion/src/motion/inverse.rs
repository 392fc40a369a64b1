//! Inverse path: exponential maps -> optional Savitzky-Golay smoothing at
//! the model rate -> slerp upsampling to the output rate -> Euler angles in
//! each joint's own channel order (nearest to the previous frame) -> a BVH
//! with the original skeleton, every other channel (root, legs, fingers)
//! taken from a reference pose ([`mean_pose`] or a frame of a BVH).
//!
//! Owns: [`InverseParams`], [`expmaps_to_bvh`] and [`mean_pose`]. Must not
//! touch files or tables: `gesture features2bvh` reads and writes them.

use super::source_position;
use crate::geometry::fk::{local_rotation, rotation_channels};
use crate::geometry::rotation::{self, Axis, Quat};
use gesture_core::error::InputError;
use gesture_formats::bvh::Bvh;
use gesture_signal::savgol::savgol;

/// The mean pose of `b`'s frames, as one frame of channel values: each
/// joint's rotation is the normalised sum of its quaternions (signs aligned
/// to the first frame's), written back in the joint's channel order;
/// position channels are averaged. A reference pose for the inverse path.
pub fn mean_pose(b: &Bvh) -> Vec<f32> {
    let n = b.num_frames();
    let mut out = vec![0.0f32; b.channels_per_frame()];
    if n == 0 {
        return out;
    }
    for j in &b.joints {
        let rot = rotation_channels(j);
        if rot.len() == 3 {
            let first = local_rotation(j, b.frame(0));
            let mut sum = [0.0; 4];
            for f in 0..n {
                let q = local_rotation(j, b.frame(f));
                let sign = if q.iter().zip(first).map(|(a, c)| a * c).sum::<f64>() < 0.0 {
                    -1.0
                } else {
                    1.0
                };
                for k in 0..4 {
                    sum[k] += sign * q[k];
                }
            }
            let near = [0, 1, 2].map(|c| f64::from(b.frame(0)[rot[c].1]));
            let e = rotation::quat_to_euler(
                rotation::normalize(sum),
                &[rot[0].0, rot[1].0, rot[2].0],
                near,
            );
            for c in 0..3 {
                out[rot[c].1] = e[c] as f32;
            }
        }
        for (i, ch) in j.channels.iter().enumerate() {
            let idx = j.first_channel + i;
            if !ch.is_rotation() || rot.len() != 3 {
                out[idx] =
                    ((0..n).map(|f| f64::from(b.frame(f)[idx])).sum::<f64>() / n as f64) as f32;
            }
        }
    }
    out
}

/// How to turn exponential maps back into a BVH.
#[derive(Debug, Clone)]
pub struct InverseParams {
    /// Rate of the exponential maps, Hz.
    pub fps_in: f64,
    /// Rate of the BVH to write, Hz.
    pub fps_out: f64,
    /// Savitzky-Golay (window, order) applied at `fps_in`, if any.
    pub smooth: Option<(usize, usize)>,
}

/// Rotation axes of a joint's channels, in order (it has three: see [`select_joints`]).
fn axes_of(b: &Bvh, joint: usize) -> [Axis; 3] {
    let r = rotation_channels(&b.joints[joint]);
    [r[0].0, r[1].0, r[2].0]
}

/// A BVH on `skeleton`'s hierarchy from `expmap` (`frames * 3 * joints.len()`
/// values), every channel not driven by the joints taken from `reference`
/// (one frame of channel values).
pub fn expmaps_to_bvh(
    skeleton: &Bvh,
    joints: &[usize],
    expmap: &[f64],
    reference: &[f32],
    p: &InverseParams,
) -> Result<Bvh, InputError> {
    let dims = joints.len() * 3;
    let channels = skeleton.channels_per_frame();
    if reference.len() != channels {
        return Err(InputError::new(format!(
            "reference pose has {} channel values, the skeleton {channels}",
            reference.len()
        )));
    }
    if dims == 0 || !expmap.len().is_multiple_of(dims) {
        return Err(InputError::new(format!(
            "{} exp-map values are not whole frames of {dims}",
            expmap.len()
        )));
    }
    if !(p.fps_in > 0.0 && p.fps_out > 0.0) {
        return Err(InputError::new("frame rates must be positive"));
    }
    let n_in = expmap.len() / dims;
    let mut data = expmap.to_vec();
    if let Some((window, order)) = p.smooth {
        for d in 0..dims {
            let series: Vec<f64> = (0..n_in).map(|i| data[i * dims + d]).collect();
            let smoothed = savgol(&series, window, order)
                .map_err(|e| InputError::at("--smooth", e.to_string()))?;
            for (i, v) in smoothed.into_iter().enumerate() {
                data[i * dims + d] = v;
            }
        }
    }
    let quats: Vec<Quat> = data
        .chunks(3)
        .map(|r| rotation::expmap_to_quat([r[0], r[1], r[2]]))
        .collect();
    let n_out = if n_in == 0 {
        0
    } else {
        (((n_in - 1) as f64 / p.fps_in) * p.fps_out + 1e-6).floor() as usize + 1
    };
    let axes: Vec<[Axis; 3]> = joints.iter().map(|&j| axes_of(skeleton, j)).collect();
    let slots: Vec<Vec<usize>> = joints
        .iter()
        .map(|&j| {
            rotation_channels(&skeleton.joints[j])
                .iter()
                .map(|c| c.1)
                .collect()
        })
        .collect();
    let mut motion = Vec::with_capacity(n_out * channels);
    let mut prev = reference.to_vec();
    for m in 0..n_out {
        let (i, u) = source_position(m as f64 / p.fps_out, p.fps_in, n_in);
        let mut frame = reference.to_vec();
        for (s, _) in joints.iter().enumerate() {
            let qa = quats[i * joints.len() + s];
            let q = if u == 0.0 {
                qa
            } else {
                rotation::slerp(qa, quats[(i + 1).min(n_in - 1) * joints.len() + s], u)
            };
            let near = [0, 1, 2].map(|c| f64::from(prev[slots[s][c]]));
            let e = rotation::quat_to_euler(q, &axes[s], near);
            for c in 0..3 {
                frame[slots[s][c]] = e[c] as f32;
            }
        }
        motion.extend_from_slice(&frame);
        prev = frame;
    }
    Ok(Bvh {
        joints: skeleton.joints.clone(),
        frame_time: 1.0 / p.fps_out,
        motion,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::fk::global_transforms;
    use crate::motion::forward::{grid_frames, sample_on_grid};
    use crate::motion::select_joints;
    use crate::motion::tests::{chain, smooth_bvh};

    #[test]
    fn same_rate_round_trip_reproduces_rotations_and_positions() {
        let b = smooth_bvh(120);
        let joints = select_joints(&b, &chain()).unwrap();
        let g = sample_on_grid(&b, &joints, 60.0, grid_frames(&b, 60.0));
        assert_eq!(g.frames, 120);
        let back = expmaps_to_bvh(
            &b,
            &joints,
            &g.expmap,
            b.frame(0),
            &InverseParams {
                fps_in: 60.0,
                fps_out: 60.0,
                smooth: None,
            },
        )
        .unwrap();
        assert_eq!(back.num_frames(), 120);
        for f in 0..120 {
            for &j in &joints {
                let a = local_rotation(&b.joints[j], b.frame(f));
                let c = local_rotation(&back.joints[j], back.frame(f));
                assert!(rotation::angle_between(a, c) < 1e-4, "frame {f} joint {j}");
            }
        }
    }

    #[test]
    fn sixty_to_twenty_to_sixty_stays_within_the_stated_bound() {
        // Bound: slerp between 20 fps samples of motion at <= 1 Hz and <= 40 deg
        // amplitude deviates at most A (2 pi f)^2 h^2 / 8 ~ 0.009 rad; 0.01 is checked.
        let b = smooth_bvh(600);
        let joints = select_joints(&b, &chain()).unwrap();
        let g = sample_on_grid(&b, &joints, 20.0, grid_frames(&b, 20.0));
        assert_eq!(g.frames, 200);
        let back = expmaps_to_bvh(
            &b,
            &joints,
            &g.expmap,
            b.frame(0),
            &InverseParams {
                fps_in: 20.0,
                fps_out: 60.0,
                smooth: None,
            },
        )
        .unwrap();
        assert_eq!(back.num_frames(), 598);
        let mut worst: f64 = 0.0;
        for f in 0..back.num_frames() {
            for &j in &joints {
                let a = local_rotation(&b.joints[j], b.frame(f));
                let c = local_rotation(&back.joints[j], back.frame(f));
                worst = worst.max(rotation::angle_between(a, c));
            }
        }
        assert!(worst < 0.01, "worst {worst} rad");
        // Frames on the 20 fps grid come back exactly (hip-centric: root zeroed).
        let hip_centric = |b: &Bvh, f: usize| {
            let mut v = b.frame(f).to_vec();
            v[..6].fill(0.0);
            global_transforms(b, &v)
        };
        let (a, c) = (hip_centric(&b, 30), hip_centric(&back, 30));
        for &j in &joints {
            let d: f64 = (0..3)
                .map(|k| (a[j].1[k] - c[j].1[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d < 1e-3, "{d}");
        }
    }

    #[test]
    fn mean_pose_of_a_symmetric_swing_is_the_middle() {
        let b = smooth_bvh(2);
        let mut two = b.clone();
        // Frame 0 and frame 1 differ only by +-10 deg about Spine's Z.
        let spine = b.joint_index("Spine").unwrap();
        let c = b.joints[spine].first_channel;
        let frames = two.motion.len() / 2;
        two.motion[c] = 10.0;
        two.motion[frames + c] = -10.0;
        for k in 0..frames {
            if k != c {
                two.motion[frames + k] = two.motion[k];
            }
        }
        let m = mean_pose(&two);
        assert!(m[c].abs() < 1e-4, "{}", m[c]);
        assert_eq!(m[c + 1], two.motion[c + 1]);
    }

    #[test]
    fn smoothing_keeps_a_linear_sweep() {
        let b = smooth_bvh(10);
        let joints = select_joints(&b, &chain()[..1]).unwrap();
        let e: Vec<f64> = (0..30).flat_map(|i| [0.01 * i as f64, 0.0, 0.2]).collect();
        let p = InverseParams {
            fps_in: 20.0,
            fps_out: 20.0,
            smooth: Some((9, 3)),
        };
        let out = expmaps_to_bvh(&b, &joints, &e, b.frame(0), &p).unwrap();
        let p0 = InverseParams { smooth: None, ..p };
        let raw = expmaps_to_bvh(&b, &joints, &e, b.frame(0), &p0).unwrap();
        for (a, c) in out.motion.iter().zip(&raw.motion) {
            assert!((a - c).abs() < 1e-3, "{a} vs {c}");
        }
    }
}
