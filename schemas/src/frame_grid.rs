//! The frame grid every per-frame table shares.
//!
//! Frame `k` of a recording is the instant `k / fps` seconds from the start of
//! the recording's audio (k = 0, 1, ...). A sentence spanning
//! `[start_s, end_s)` owns the frames whose instants fall inside that span:
//! `frame_start = ceil(start_s * fps)` up to, not including,
//! `ceil(end_s * fps)`. Frame `i` of the sentence is recording frame
//! `frame_start + i`, at time `(frame_start + i) / fps`. Motion, audio and text
//! features all use this one definition, so every per-frame table of a
//! sentence has the same number of rows at the same instants.

/// Times within this many seconds of a grid instant count as on it, so that
/// `1.5 s * 20 fps` is frame 30 and not 31 after float rounding.
const ON_GRID_TOLERANCE_S: f64 = 1e-6;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameGrid {
    /// Frames per second (the model rate, 20 in the paper).
    pub fps: f64,
}

impl FrameGrid {
    pub fn new(fps: f64) -> Self {
        Self { fps }
    }

    /// First frame at or after `t` seconds.
    pub fn first_frame_at_or_after(&self, t: f64) -> i64 {
        (t * self.fps - ON_GRID_TOLERANCE_S * self.fps).ceil() as i64
    }

    /// Frame range `[first, end)` whose instants lie in `[start_s, end_s)`.
    pub fn frames_in(&self, start_s: f64, end_s: f64) -> (i64, i64) {
        let first = self.first_frame_at_or_after(start_s);
        let end = self.first_frame_at_or_after(end_s).max(first);
        (first, end)
    }

    /// Time of recording frame `k`, seconds.
    pub fn time_of(&self, k: i64) -> f64 {
        k as f64 / self.fps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_on_the_grid_are_not_pushed_to_the_next_frame() {
        let g = FrameGrid::new(20.0);
        assert_eq!(g.frames_in(1.5, 2.0), (30, 40));
        assert_eq!(g.frames_in(0.1 + 0.2, 0.7), (6, 14));
    }

    #[test]
    fn a_span_owns_the_instants_inside_it() {
        let g = FrameGrid::new(20.0);
        // 0.51 .. 0.69: instants 0.55 (11), 0.60, 0.65 (13).
        assert_eq!(g.frames_in(0.51, 0.69), (11, 14));
        assert!((g.time_of(11) - 0.55).abs() < 1e-12);
        // Empty or reversed spans own nothing.
        assert_eq!(g.frames_in(0.52, 0.53), (11, 11));
        assert_eq!(g.frames_in(0.9, 0.1), (18, 18));
    }
}
