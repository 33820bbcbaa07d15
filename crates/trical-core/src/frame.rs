//! Rigid transforms: a rotation matrix and a translation in millimetres.
//!
//! trical composes many short chains (FK runs millions of times in planning and
//! identification), so a frame is a plain 3×3 matrix plus a vector on the stack:
//! composition is 27 multiply-adds and never allocates.

use nalgebra::{Matrix3, Vector3};

/// A rigid transform `x ↦ r·x + p` (rotation `r`, translation `p` in mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Rotation matrix (columns are the frame's axes in the parent frame).
    pub r: Matrix3<f64>,
    /// Origin of the frame in the parent frame, mm.
    pub p: Vector3<f64>,
}

impl Default for Frame {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Frame {
    /// The identity transform.
    pub const IDENTITY: Frame = Frame {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        p: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A frame from a rotation and a translation.
    pub fn new(r: Matrix3<f64>, p: Vector3<f64>) -> Self {
        Self { r, p }
    }

    /// Pure translation `Tr(x, y, z)`.
    pub fn translation(x: f64, y: f64, z: f64) -> Self {
        Self {
            r: Matrix3::identity(),
            p: Vector3::new(x, y, z),
        }
    }

    /// Pure rotation.
    pub fn rotation(r: Matrix3<f64>) -> Self {
        Self {
            r,
            p: Vector3::zeros(),
        }
    }

    /// The ZYX frame of thesis eq. 3.5: `Tr(x,y,z) Rz(alpha) Ry(beta) Rx(gamma)`, angles in rad.
    pub fn from_xyz_zyx(xyz: [f64; 3], zyx: [f64; 3]) -> Self {
        Self {
            r: rot_z(zyx[0]) * rot_y(zyx[1]) * rot_x(zyx[2]),
            p: Vector3::new(xyz[0], xyz[1], xyz[2]),
        }
    }

    /// The ZYX angles (alpha, beta, gamma) in rad of this frame's rotation, the inverse of
    /// [`Frame::from_xyz_zyx`]. At the gimbal lock (|beta| = 90°) gamma is set to 0.
    pub fn zyx(&self) -> [f64; 3] {
        zyx_from_matrix(&self.r)
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Frame {
        let rt = self.r.transpose();
        Frame {
            r: rt,
            p: -(rt * self.p),
        }
    }

    /// Apply the transform to a point.
    #[inline]
    pub fn transform_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.p
    }

    /// Apply only the rotation to a vector.
    #[inline]
    pub fn transform_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.r * v
    }

    /// The homogeneous 4×4 matrix, row-major.
    pub fn to_rows(&self) -> [[f64; 4]; 4] {
        let r = &self.r;
        let p = &self.p;
        [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)], p[0]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)], p[1]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)], p[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    /// A frame from a row-major homogeneous 4×4 matrix; the last row is ignored.
    pub fn from_rows(m: &[[f64; 4]; 4]) -> Frame {
        Frame {
            r: Matrix3::new(
                m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
            ),
            p: Vector3::new(m[0][3], m[1][3], m[2][3]),
        }
    }

    /// Position difference (mm) and rotation difference (rad, the angle of `r⁻¹·other.r`).
    pub fn distance(&self, other: &Frame) -> (f64, f64) {
        let dp = (self.p - other.p).norm();
        (dp, rotation_angle(&(self.r.transpose() * other.r)))
    }
}

impl std::ops::Mul for Frame {
    type Output = Frame;
    #[inline]
    fn mul(self, rhs: Frame) -> Frame {
        Frame {
            r: self.r * rhs.r,
            p: self.r * rhs.p + self.p,
        }
    }
}

impl std::ops::Mul<&Frame> for &Frame {
    type Output = Frame;
    #[inline]
    fn mul(self, rhs: &Frame) -> Frame {
        Frame {
            r: self.r * rhs.r,
            p: self.r * rhs.p + self.p,
        }
    }
}

/// Rotation about x by `a` rad.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `a` rad.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `a` rad.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// ZYX angles (alpha about z, beta about y, gamma about x) of `r = Rz Ry Rx`, in rad.
pub fn zyx_from_matrix(r: &Matrix3<f64>) -> [f64; 3] {
    let sb = (-r[(2, 0)]).clamp(-1.0, 1.0);
    let cb = r[(0, 0)].hypot(r[(1, 0)]);
    let beta = sb.atan2(cb);
    if cb > 1e-12 {
        let alpha = r[(1, 0)].atan2(r[(0, 0)]);
        let gamma = r[(2, 1)].atan2(r[(2, 2)]);
        [alpha, beta, gamma]
    } else {
        // Gimbal lock: only alpha ∓ gamma is defined; put it all into alpha.
        let alpha = (-r[(0, 1)]).atan2(r[(1, 1)]);
        [alpha, beta, 0.0]
    }
}

/// The angle (rad, in [0, π]) of a rotation matrix, computed robustly for small angles
/// from the skew part and the trace together.
pub fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    let w = rotation_log(r);
    w.norm()
}

/// The rotation vector (axis × angle, rad) of a rotation matrix: the inverse of the
/// exponential map. Accurate near 0 and near π.
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let skew = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let s = 0.5 * skew.norm(); // sin θ
    let c = 0.5 * (r.trace() - 1.0); // cos θ
    let theta = s.atan2(c);
    if s > 1e-6 {
        skew * (theta / (2.0 * s))
    } else if c > 0.0 {
        // θ ≈ 0: sin θ ≈ θ, the skew part is the answer to third order.
        skew * 0.5
    } else {
        // θ ≈ π: axis from the diagonal of (R + I)/2 = a aᵀ.
        let b = (r + Matrix3::identity()) * 0.5;
        let i = if b[(0, 0)] >= b[(1, 1)] && b[(0, 0)] >= b[(2, 2)] {
            0
        } else if b[(1, 1)] >= b[(2, 2)] {
            1
        } else {
            2
        };
        let mut axis = b.column(i).into_owned();
        axis /= axis.norm();
        // Keep the sign consistent with the (small) skew part.
        if axis.dot(&skew) < 0.0 {
            axis = -axis;
        }
        axis * theta
    }
}
