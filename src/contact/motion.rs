//! Where an instrument's pose comes from: its scripted path, or a pose (and
//! velocity) set from outside for the end of each step (a rapier link, a ROS
//! command). Frames: W = world (the object's frame, see the config docs),
//! I = the instrument's local frame (its shape is given in I).

use nalgebra::{SMatrix, SVector, Vector3};

/// Pose X_WI of an instrument frame I in the world W and its rates.
///
/// * `p_WI` (m): origin of I in W; `R_WI`: rotation of I in W.
/// * `rot` (rad): 2D `[0, 0, θ]`, 3D the rotation vector of `R_WI`.
/// * `v_WI` (m/s): velocity of the origin; `w_WI` (rad/s): angular
///   velocity (2D: only the z component is used).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidPose<const D: usize> {
    pub p_WI: SVector<f64, D>,
    pub R_WI: SMatrix<f64, D, D>,
    pub rot: Vector3<f64>,
    pub v_WI: SVector<f64, D>,
    pub w_WI: Vector3<f64>,
}

impl<const D: usize> RigidPose<D> {
    /// World position of local point q: p_WQ = p_WI + R_WI q.
    pub fn apply(&self, q: &SVector<f64, D>) -> SVector<f64, D> {
        self.p_WI + self.R_WI * q
    }

    /// Local coordinates of world point x: q = R_WIᵀ (x − p_WI).
    pub fn inverse_apply(&self, x: &SVector<f64, D>) -> SVector<f64, D> {
        self.R_WI.transpose() * (x - self.p_WI)
    }

    /// World position, velocity and acceleration of local point q under the
    /// rigid motion (v, ω constant over the step): x = p + R q,
    /// ẋ = v + ω × (R q), ẍ = ω × (ω × R q).
    pub fn point_motion(&self, q: &SVector<f64, D>) -> [SVector<f64, D>; 3] {
        let rq = self.R_WI * q;
        let mut v = self.v_WI;
        let mut a = SVector::<f64, D>::zeros();
        if D == 2 {
            let w = self.w_WI.z;
            let perp = [-rq[1], rq[0]];
            for k in 0..2 {
                v[k] += w * perp[k];
                a[k] = -w * w * rq[k];
            }
        } else {
            let r3 = Vector3::new(rq[0], rq[1], rq[2]);
            let wv = self.w_WI.cross(&r3);
            let wa = self.w_WI.cross(&wv);
            for k in 0..3 {
                v[k] += wv[k];
                a[k] = wa[k];
            }
        }
        [self.p_WI + rq, v, a]
    }

    /// The pose as written in instruments.csv: 2D [x, y, θ], 3D
    /// [x, y, z, rx, ry, rz].
    pub fn row(&self) -> Vec<f64> {
        let mut r: Vec<f64> = self.p_WI.iter().copied().collect();
        if D == 2 {
            r.push(self.rot.z);
        } else {
            r.extend(self.rot.iter());
        }
        r
    }
}

/// Where an instrument's pose comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion<const D: usize> {
    /// The instrument's scripted path (its waypoints).
    Scripted,
    /// Set from outside: the pose at the end of the last step that set it,
    /// held until set again.
    Set(RigidPose<D>),
}
