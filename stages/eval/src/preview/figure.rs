//! The stick figure of one motion: the upper body's joints (the chains from
//! the root to the head and the hands) placed by forward kinematics at each
//! preview time, and the bones between them. Owns the joint choice and the
//! two projections (front: x-y, side: z-y; BVH's y is up).

use gesture_formats::bvh::Bvh;
use gesture_motion::geometry::fk::{chain_mask, global_transforms};
use gesture_motion::geometry::rotation::rotate;

/// Joints the figure ends in, when the skeleton has them.
/// The chains' ends: the Trinity skeleton's names, then the smplx ones.
const ENDS: [&str; 6] = [
    "Head",
    "LeftHand",
    "RightHand",
    "head",
    "left_wrist",
    "right_wrist",
];

/// One motion's figure: points per preview frame, and bones as point pairs.
pub struct Figure {
    /// Per frame, every point's global position (file units, usually cm).
    pub frames: Vec<Vec<[f64; 3]>>,
    /// Pairs of point indices.
    pub bones: Vec<(usize, usize)>,
    /// The point drawn as the head's centre (half way to its end site when
    /// the file has one), and the head's radius in file units.
    pub head: Option<(usize, f64)>,
    /// Mean root position over the frames: the centre of the views.
    pub centre: [f64; 3],
}

/// Which view a point is projected for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Looking at the figure's front: x right, y up.
    Front,
    /// From the side: z right, y up.
    Side,
}

impl View {
    pub const ALL: [View; 2] = [View::Front, View::Side];

    pub fn label(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Side => "side",
        }
    }

    /// (horizontal, vertical) of `p` relative to `centre`, y up.
    pub fn project(self, p: [f64; 3], centre: [f64; 3]) -> (f64, f64) {
        let h = match self {
            View::Front => p[0] - centre[0],
            View::Side => p[2] - centre[2],
        };
        (h, p[1] - centre[1])
    }
}

impl Figure {
    /// The figure of `b` at each of `times` (s from the file's start; the
    /// nearest frame, the last one past the end).
    pub fn new(b: &Bvh, times: &[f64]) -> Self {
        let ends: Vec<usize> = ENDS.iter().filter_map(|n| b.joint_index(n)).collect();
        let mask = if ends.is_empty() {
            vec![true; b.joints.len()]
        } else {
            chain_mask(b, &ends)
        };
        let joints: Vec<usize> = (0..b.joints.len()).filter(|&j| mask[j]).collect();
        let point_of = |j: usize| joints.iter().position(|&k| k == j);
        let bones: Vec<(usize, usize)> = joints
            .iter()
            .enumerate()
            .filter_map(|(i, &j)| Some((point_of(b.joints[j].parent?)?, i)))
            .collect();
        let head_joint = b.joint_index("Head").or_else(|| b.joint_index("head"));
        let head_end = head_joint.and_then(|h| b.joints[h].end_site.map(|o| (h, o)));
        let head = match (head_end, head_joint) {
            (Some((_, o)), _) => Some((
                joints.len(),
                0.45 * o.iter().map(|v| v * v).sum::<f64>().sqrt(),
            )),
            (None, Some(h)) => point_of(h).map(|p| (p, 9.0)),
            (None, None) => None,
        };
        let n = b.num_frames();
        let fps = b.fps();
        let frames: Vec<Vec<[f64; 3]>> = times
            .iter()
            .map(|&t| {
                let i = ((t * fps).round().max(0.0) as usize).min(n.saturating_sub(1));
                if n == 0 {
                    return vec![[0.0; 3]; joints.len() + usize::from(head_end.is_some())];
                }
                let g = global_transforms(b, b.frame(i));
                let mut pts: Vec<[f64; 3]> = joints.iter().map(|&j| g[j].1).collect();
                if let Some((h, offset)) = head_end {
                    let (q, p) = g[h];
                    let o = rotate(q, offset);
                    pts.push([p[0] + o[0] / 2.0, p[1] + o[1] / 2.0, p[2] + o[2] / 2.0]);
                }
                pts
            })
            .collect();
        let mut centre = [0.0; 3];
        for f in &frames {
            if let Some(root) = f.first() {
                for d in 0..3 {
                    centre[d] += root[d] / frames.len() as f64;
                }
            }
        }
        Self {
            frames,
            bones,
            head,
            centre,
        }
    }

    /// (min, max) of the projections in `view` over every frame and point,
    /// horizontally and vertically.
    pub fn extent(&self, view: View) -> ([f64; 2], [f64; 2]) {
        let (mut h, mut v) = (
            [f64::INFINITY, f64::NEG_INFINITY],
            [f64::INFINITY, f64::NEG_INFINITY],
        );
        for p in self.frames.iter().flatten() {
            let (x, y) = view.project(*p, self.centre);
            h = [h[0].min(x), h[1].max(x)];
            v = [v[0].min(y), v[1].max(y)];
        }
        (h, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_formats::bvh::parse;

    const ARM: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Head\n {\n  OFFSET 0 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 20 0\n  }\n }\n JOINT RightHand\n {\n  OFFSET -30 40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n }\n JOINT LeftUpLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n0 100 0 0 0 0 0 0 0 0 0 0 0 0 0\n5 100 0 0 0 0 0 0 0 0 0 0 0 0 0\n";

    #[test]
    fn the_figure_has_the_upper_body_chains_and_the_head_above_the_neck() {
        let b = parse(ARM).unwrap();
        let f = Figure::new(&b, &[0.0, 0.4, 0.6, 9.0]);
        // Hips, Head, RightHand and the head's centre; the leg is left out.
        assert_eq!(f.frames[0].len(), 4);
        assert_eq!(f.bones, vec![(0, 1), (0, 2)]);
        assert_eq!(f.head, Some((3, 9.0)));
        assert_eq!(f.frames[0][3], [0.0, 160.0, 0.0]);
        // 0.4 s is nearest frame 1 (t = 0.5); 9 s is past the end: the last frame.
        assert_eq!(f.frames[1][0][0], 5.0);
        assert_eq!(f.frames[3][0][0], 5.0);
        assert_eq!(f.centre, [3.75, 100.0, 0.0]);
        let (h, v) = f.extent(View::Front);
        assert_eq!(v, [0.0, 60.0]);
        assert_eq!(h, [-33.75, 1.25]);
    }
}
