"""BC as the GENEA Leaderboard computes it, for tests/evaluate.rs.

The code below is `emage_evaltools/metric_modified.py`'s class BC and its
call in `exp_eval_metrics.py` (GENEALeaderboard/objective_metric), kept
line for line where it computes: librosa's onset_detect at 16 kHz, hop
512, on the speech from 2 s to (t - 60) / 30 s; velocities by central
differences; argrelextrema order 7; the 0.10 threshold read at the
window's index; GAHR with sigma 0.3 both ways; the mean over sequences
weighted by t - 120. Two things are parameters here: the frame rate (the
trims are round(2 fps) frames, 60 at the Leaderboard's 30 fps) and the
beat joints (every joint of the saved positions but the first), and
`mmae` (EMAGE's mean-velocity file, which we do not have) is each joint's
mean speed over the natural positions given, as ours.

usage: beat_consistency.py POSITIONS_DIR AUDIO_DIR FPS
  POSITIONS_DIR: gesture evaluate --save-positions's positions/natural
  (STEM.npy, frames x joints x 3, cm). Prints JSON: the onsets of each
  stem and BC's a2m / m2a.
"""
import glob
import json
import math
import os
import sys

import librosa
import numpy as np
from scipy.signal import argrelextrema


def velocities(data_each_file, pose_fps):
    joints = data_each_file.transpose(1, 0)
    dt = 1 / pose_fps
    init_vel = (joints[:, 1:2] - joints[:, :1]) / dt
    middle_vel = (joints[:, 2:] - joints[:, 0:-2]) / (2 * dt)
    final_vel = (joints[:, -1:] - joints[:, -2:-1]) / dt
    vel = np.concatenate([init_vel, middle_vel, final_vel], 1).transpose(1, 0).reshape(
        data_each_file.shape[0], -1, 3)
    return np.linalg.norm(vel, axis=2)


class BC:
    def __init__(self, mmae, upper_body, sigma=0.3, order=7):
        self.sigma, self.order, self.upper_body, self.mmae = sigma, order, upper_body, mmae
        self.threshold = 0.10
        self.counter, self.sum_a2m, self.sum_m2a = 0, 0, 0

    def load_audio(self, wave, t_start=None, t_end=None, sr_audio=16000):
        y, sr = librosa.load(wave, sr=sr_audio)
        short_y = y[t_start:t_end] if t_start is not None else y
        short_y = short_y.astype(np.float32)
        return librosa.onset.onset_detect(y=short_y, sr=sr_audio, hop_length=512, units="time")

    def load_motion(self, pose, t_start, t_end, pose_fps):
        vel = velocities(pose, pose_fps) / self.mmae
        beat_vel_all = []
        for i in range(vel.shape[1]):
            vel_mask = np.where(vel[:, i] > self.threshold)
            beat_vel = argrelextrema(vel[t_start:t_end, i], np.less, order=self.order)
            beat_vel_list = [j for j in beat_vel[0] if j in vel_mask[0]]
            beat_vel_all.append(np.array(beat_vel_list))
        return beat_vel_all

    @staticmethod
    def GAHR(a, b, sigma):
        dis_all_b2a = 0
        for b_each in b:
            l2_min = min(abs(a_each - b_each) for a_each in a)
            dis_all_b2a += math.exp(-(l2_min ** 2) / (2 * sigma ** 2))
        return dis_all_b2a / len(b)

    def compute(self, onset_bt_rms, beat_vel, length, pose_fps):
        a2m, m2a = [], []
        for its, beat_vel_each in enumerate(beat_vel):
            if its not in self.upper_body:
                continue
            if beat_vel_each.size == 0:
                a2m.append(0)
                m2a.append(0)
                continue
            pose_bt = beat_vel_each / pose_fps
            a2m.append(self.GAHR(pose_bt, onset_bt_rms, self.sigma))
            m2a.append(self.GAHR(onset_bt_rms, pose_bt, self.sigma))
        self.sum_a2m += (sum(a2m) / len(self.upper_body)) * length
        self.sum_m2a += (sum(m2a) / len(self.upper_body)) * length
        self.counter += length


def main():
    positions, audio, fps = sys.argv[1], sys.argv[2], float(sys.argv[3])
    files = sorted(glob.glob(os.path.join(positions, "*.npy")))
    seqs = {os.path.splitext(os.path.basename(f))[0]: np.load(f) for f in files}
    # Each joint's mean speed over every frame of natural motion.
    speeds = np.concatenate([velocities(p.reshape(p.shape[0], -1), fps) for p in seqs.values()], 0)
    mmae = speeds.mean(0)
    joints = next(iter(seqs.values())).shape[1]
    bc = BC(mmae, list(range(1, joints)))
    trim = int(round(2 * fps))
    out = {"onsets": {}}
    for stem, p in seqs.items():
        t = p.shape[0]
        wav = os.path.join(audio, stem + ".wav")
        onsets = bc.load_audio(wav, t_start=2 * 16000, t_end=int((t - trim) / fps * 16000))
        out["onsets"][stem] = [float(x) for x in onsets]
        beats = bc.load_motion(p.reshape(t, -1), trim, t - trim, fps)
        bc.compute(onsets, beats, t - 2 * trim, fps)
    out["bc_a2m"] = bc.sum_a2m / bc.counter
    out["bc_m2a"] = bc.sum_m2a / bc.counter
    print(json.dumps(out))


if __name__ == "__main__":
    main()
