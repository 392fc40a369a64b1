//! Rotations: Euler angles in any BVH channel order, unit quaternions,
//! matrices, exponential maps (axis * angle) and slerp.
//!
//! BVH convention: the rotation channels of a joint, read left to right, are
//! intrinsic rotations, so `Zrotation Xrotation Yrotation` with angles
//! (z, x, y) in degrees is `R = Rz(z) * Rx(x) * Ry(y)`, applied to column
//! vectors in the joint's frame. All math is in f64.

use std::f64::consts::PI;

/// Unit quaternion `[w, x, y, z]`.
pub type Quat = [f64; 4];
/// Row-major 3x3 matrix.
pub type Mat3 = [[f64; 3]; 3];

/// Rotation axis of one channel: 0 = X, 1 = Y, 2 = Z.
pub type Axis = usize;

pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

pub fn axis_quat(axis: Axis, angle_rad: f64) -> Quat {
    let (s, c) = (angle_rad / 2.0).sin_cos();
    let mut q = [c, 0.0, 0.0, 0.0];
    q[1 + axis] = s;
    q
}

pub fn mul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

pub fn conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

pub fn normalize(q: Quat) -> Quat {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n == 0.0 { IDENTITY } else { q.map(|x| x / n) }
}

/// `q` applied to vector `v`.
pub fn rotate(q: Quat, v: [f64; 3]) -> [f64; 3] {
    let p = mul(mul(q, [0.0, v[0], v[1], v[2]]), conj(q));
    [p[1], p[2], p[3]]
}

/// Euler angles (degrees) in channel order `axes` to a quaternion.
pub fn euler_to_quat(axes: &[Axis; 3], degrees: [f64; 3]) -> Quat {
    let mut q = IDENTITY;
    for (a, d) in axes.iter().zip(degrees) {
        q = mul(q, axis_quat(*a, d.to_radians()));
    }
    q
}

pub fn quat_to_mat(q: Quat) -> Mat3 {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Quaternion to Euler angles (degrees) in channel order `axes` (three
/// distinct axes, as BVH uses), the solution nearest to `near` (degrees,
/// each angle unwrapped by multiples of 360): consecutive frames stay
/// continuous.
pub fn quat_to_euler(q: Quat, axes: &[Axis; 3], near: [f64; 3]) -> [f64; 3] {
    let m = quat_to_mat(q);
    let (i, j, k) = (axes[0], axes[1], axes[2]);
    // +1 for the cyclic orders XYZ, YZX, ZXY; -1 for the others.
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    // cos(b) from two entries rather than from asin: exact near gimbal lock.
    let cb = m[i][i].hypot(m[i][j]);
    let b = (s * m[i][k]).atan2(cb);
    let (a, c) = if cb > 1e-9 {
        ((-s * m[j][k]).atan2(m[k][k]), (-s * m[i][j]).atan2(m[i][i]))
    } else {
        // Gimbal lock: only a +/- c is defined; put it all in a.
        ((s * m[k][j]).atan2(m[j][j]), 0.0)
    };
    let first = [a.to_degrees(), b.to_degrees(), c.to_degrees()];
    // The other solution of the same rotation: (a + 180, 180 - b, c + 180).
    let second = [first[0] + 180.0, 180.0 - first[1], first[2] + 180.0];
    let unwrap = |e: [f64; 3]| {
        let mut out = e;
        for (o, n) in out.iter_mut().zip(near) {
            *o += 360.0 * ((n - *o) / 360.0).round();
        }
        out
    };
    let dist = |e: &[f64; 3]| {
        e.iter()
            .zip(near)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
    };
    let (x, y) = (unwrap(first), unwrap(second));
    if dist(&x) <= dist(&y) { x } else { y }
}

/// Exponential map (axis * angle, radians) of a quaternion, angle in [0, pi].
pub fn quat_to_expmap(q: Quat) -> [f64; 3] {
    let q = if q[0] < 0.0 { q.map(|x| -x) } else { q };
    let v = [q[1], q[2], q[3]];
    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if s < 1e-12 {
        // Small angle: angle ~ 2 s, axis * angle ~ 2 v.
        return v.map(|x| 2.0 * x);
    }
    let angle = 2.0 * s.atan2(q[0]);
    v.map(|x| x / s * angle)
}

/// The exponential map of `q` nearest to `prev`: `axis * (angle + 2 pi k)`
/// all describe the same rotation, and choosing by proximity removes the
/// 2 pi jumps a sequence would otherwise show near angle = pi.
pub fn quat_to_expmap_near(q: Quat, prev: [f64; 3]) -> [f64; 3] {
    let r = quat_to_expmap(q);
    let angle = norm(r);
    if angle < 1e-12 {
        return r;
    }
    let axis = r.map(|x| x / angle);
    let mut best = r;
    let mut best_d = dist2(r, prev);
    for k in [-2.0, -1.0, 1.0, 2.0] {
        let c = axis.map(|x| x * (angle + 2.0 * PI * k));
        let d = dist2(c, prev);
        if d < best_d {
            best = c;
            best_d = d;
        }
    }
    best
}

pub fn expmap_to_quat(r: [f64; 3]) -> Quat {
    let angle = norm(r);
    if angle < 1e-12 {
        return normalize([1.0, r[0] / 2.0, r[1] / 2.0, r[2] / 2.0]);
    }
    let (s, c) = (angle / 2.0).sin_cos();
    [c, r[0] / angle * s, r[1] / angle * s, r[2] / angle * s]
}

/// Spherical linear interpolation from `a` (u = 0) to `b` (u = 1), along
/// the shorter arc.
pub fn slerp(a: Quat, b: Quat, u: f64) -> Quat {
    let mut dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let b = if dot < 0.0 {
        dot = -dot;
        b.map(|x| -x)
    } else {
        b
    };
    if dot > 1.0 - 1e-10 {
        return normalize([0, 1, 2, 3].map(|i| a[i] + u * (b[i] - a[i])));
    }
    let theta = dot.clamp(-1.0, 1.0).acos();
    let (wa, wb) = (
        ((1.0 - u) * theta).sin() / theta.sin(),
        (u * theta).sin() / theta.sin(),
    );
    [0, 1, 2, 3].map(|i| wa * a[i] + wb * b[i])
}

/// Angle of the rotation taking `a` to `b`, radians.
pub fn angle_between(a: Quat, b: Quat) -> f64 {
    let d = mul(conj(a), b);
    2.0 * norm([d[1], d[2], d[3]]).atan2(d[0].abs())
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    const ORDERS: [[Axis; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];

    fn mat_mul_vec(m: Mat3, v: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
    }

    #[test]
    fn intrinsic_order_matches_matrix_products() {
        // Rz(90) * Rx(90) applied to +Y: Rx takes Y to Z, Rz leaves Z.
        let q = euler_to_quat(&[2, 0, 1], [90.0, 90.0, 0.0]);
        let v = rotate(q, [0.0, 1.0, 0.0]);
        assert!((v[2] - 1.0).abs() < 1e-12 && v[0].abs() < 1e-12, "{v:?}");
        let m = quat_to_mat(q);
        let w = mat_mul_vec(m, [0.0, 1.0, 0.0]);
        assert!((0..3).all(|i| (v[i] - w[i]).abs() < 1e-12));
    }

    #[test]
    fn euler_round_trips_in_every_order_including_gimbal_lock() {
        let angles = [
            [10.0, 20.0, 30.0],
            [-170.0, 85.0, 120.0],
            [45.0, 90.0, 10.0],
            [5.0, -90.0, -60.0],
            [0.0, 0.0, 0.0],
            [179.0, -3.0, -179.0],
        ];
        for axes in &ORDERS {
            for e in angles {
                let q = euler_to_quat(axes, e);
                let back = quat_to_euler(q, axes, e);
                let q2 = euler_to_quat(axes, back);
                assert!(angle_between(q, q2) < 1e-9, "{axes:?} {e:?} -> {back:?}");
                if e[1].abs() < 89.0 {
                    // Away from gimbal lock the nearest solution is the original.
                    assert!(
                        (0..3).all(|i| (back[i] - e[i]).abs() < 1e-7),
                        "{axes:?} {e:?} -> {back:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn expmap_round_trip_and_continuity_through_pi() {
        for r in [
            [0.3, -0.2, 0.1],
            [0.0, 0.0, 3.0],
            [1e-9, 0.0, 0.0],
            [2.0, 1.0, -1.5],
        ] {
            let q = expmap_to_quat(r);
            assert!(angle_between(q, expmap_to_quat(quat_to_expmap(q))) < 1e-12);
        }
        // A rotation about Z sweeping through pi: raw exp maps flip sign, the
        // continuous ones grow smoothly past pi.
        let mut prev = [0.0; 3];
        for i in 0..100 {
            let angle = 2.5 + i as f64 * 0.02;
            let r = quat_to_expmap_near(axis_quat(2, angle), prev);
            assert!((r[2] - angle).abs() < 1e-9, "{angle}: {r:?}");
            prev = r;
        }
    }

    #[test]
    fn slerp_ends_midpoint_and_short_arc() {
        let a = axis_quat(1, 0.2);
        let b = axis_quat(1, 1.0);
        assert!(angle_between(slerp(a, b, 0.0), a) < 1e-12);
        assert!(angle_between(slerp(a, b, 1.0), b) < 1e-12);
        assert!(angle_between(slerp(a, b, 0.5), axis_quat(1, 0.6)) < 1e-12);
        // -b is the same rotation; slerp must still take the short way.
        let mid = slerp(a, b.map(|x| -x), 0.25);
        assert!(angle_between(mid, axis_quat(1, 0.4)) < 1e-12);
    }
}
