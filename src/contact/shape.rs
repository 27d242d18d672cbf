//! What the contact engine needs of a rigid convex instrument, the same in
//! 2D and 3D: its local shape (inside test by signed areas / signed volumes,
//! boundary projection, entry point of a relative motion), its broad-phase
//! box at a pose, and its scripted motion. Implemented by the 2D
//! [`Instrument`] (a convex polygon, thesis Eq. 4.3) and the 3D
//! [`Instrument3`] (a convex hull split into fan tetrahedra).

use super::instrument::Instrument;
use super::instrument3d::Instrument3;
use super::law::ContactLaw;
use super::motion::RigidPose;
use nalgebra::{Matrix2, SVector, Vector2, Vector3};

/// A rigid convex instrument as seen by the contact engine (frame I local,
/// W world).
pub trait ContactShape<const D: usize>: Clone + Send + Sync + std::fmt::Debug {
    /// Unique name (CSV columns, constraint groups).
    fn name(&self) -> &str;
    /// Whether its contacts count for the κ switch (Eq. 4.5).
    fn drives_kappa(&self) -> bool;
    /// Narrow-area contact: remesh the object when it first touches (2D).
    fn remesh(&self) -> bool {
        false
    }
    /// Its own contact law (a scene's `friction` field); `None` = the
    /// world's default ([`crate::world::ContactSettings::law`]).
    fn contact_law(&self) -> Option<ContactLaw> {
        None
    }
    /// Pose X_WI(t) on the scripted path.
    fn scripted_pose(&self, t: f64) -> RigidPose<D>;
    /// Position, velocity, acceleration of local point q on the scripted path.
    fn scripted_point_motion(&self, q: &SVector<f64, D>, t: f64) -> [SVector<f64, D>; 3];
    /// Times where the scripted velocity changes (waypoint times).
    fn kinks(&self) -> Vec<f64>;
    /// Broad phase: world AABB (min, max) at `pose`.
    fn aabb(&self, pose: &RigidPose<D>) -> (SVector<f64, D>, SVector<f64, D>);
    /// Narrow phase: local point q inside or on the instrument (signed
    /// areas, Eq. 4.3, or signed volumes).
    fn inside_local(&self, q: &SVector<f64, D>) -> bool;
    /// Where the local segment q_prev → q_now enters the instrument, with the
    /// outward normal there; None if q_prev is inside or the segment misses.
    fn entry_point(
        &self,
        q_prev: &SVector<f64, D>,
        q_now: &SVector<f64, D>,
    ) -> Option<(SVector<f64, D>, SVector<f64, D>)>;
    /// Nearest boundary point (local) and the outward normal there.
    fn project_local(&self, q: &SVector<f64, D>) -> (SVector<f64, D>, SVector<f64, D>);
    /// Vertices of the shape (local).
    fn vertices_local(&self) -> Vec<SVector<f64, D>>;
    /// Description for summary.json.
    fn to_json(&self) -> serde_json::Value;

    /// Penetration depth (m) of world point x at `pose`: distance to the
    /// boundary if inside, else 0.
    fn depth(&self, pose: &RigidPose<D>, x: &SVector<f64, D>) -> f64 {
        let q = pose.inverse_apply(x);
        if !self.inside_local(&q) {
            return 0.0;
        }
        (self.project_local(&q).0 - q).norm()
    }
}

impl ContactShape<2> for Instrument {
    fn name(&self) -> &str {
        &self.name
    }
    fn drives_kappa(&self) -> bool {
        self.drives_kappa
    }
    fn remesh(&self) -> bool {
        self.remesh
    }
    fn contact_law(&self) -> Option<ContactLaw> {
        self.contact_law
    }
    fn scripted_pose(&self, t: f64) -> RigidPose<2> {
        let p = self.pose(t);
        let r: Matrix2<f64> = p.rotation();
        RigidPose {
            p_WI: p.p,
            R_WI: r,
            rot: Vector3::new(0.0, 0.0, p.angle),
            v_WI: p.v,
            w_WI: Vector3::new(0.0, 0.0, p.omega),
        }
    }
    fn scripted_point_motion(&self, q: &Vector2<f64>, t: f64) -> [Vector2<f64>; 3] {
        self.point_motion(q, t)
    }
    fn kinks(&self) -> Vec<f64> {
        self.path.kinks()
    }
    fn aabb(&self, pose: &RigidPose<2>) -> (Vector2<f64>, Vector2<f64>) {
        self.aabb_at(&pose.p_WI, pose.rot.z)
    }
    fn inside_local(&self, q: &Vector2<f64>) -> bool {
        q.norm() <= self.radius * (1.0 + 1e-9) && self.contains_local(q, 0.0)
    }
    fn entry_point(
        &self,
        q_prev: &Vector2<f64>,
        q_now: &Vector2<f64>,
    ) -> Option<(Vector2<f64>, Vector2<f64>)> {
        Instrument::entry_point(self, q_prev, q_now)
    }
    fn project_local(&self, q: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
        Instrument::project_local(self, q)
    }
    fn vertices_local(&self) -> Vec<Vector2<f64>> {
        self.vertices.clone()
    }
    fn to_json(&self) -> serde_json::Value {
        Instrument::to_json(self)
    }
}

impl ContactShape<3> for Instrument3 {
    fn name(&self) -> &str {
        &self.name
    }
    fn contact_law(&self) -> Option<ContactLaw> {
        self.contact_law
    }
    fn drives_kappa(&self) -> bool {
        self.drives_kappa
    }
    fn scripted_pose(&self, t: f64) -> RigidPose<3> {
        let p = self.pose(t);
        let v = self.path.point_motion(&Vector3::zeros(), t)[1];
        RigidPose {
            p_WI: p.p,
            R_WI: *p.rot.matrix(),
            rot: p.r,
            v_WI: v,
            w_WI: Vector3::zeros(),
        }
    }
    fn scripted_point_motion(&self, q: &Vector3<f64>, t: f64) -> [Vector3<f64>; 3] {
        self.point_motion(q, t)
    }
    fn kinks(&self) -> Vec<f64> {
        self.path.kinks()
    }
    fn aabb(&self, pose: &RigidPose<3>) -> (Vector3<f64>, Vector3<f64>) {
        self.aabb_at(&pose.p_WI, &pose.rot)
    }
    fn inside_local(&self, q: &Vector3<f64>) -> bool {
        self.contains_local(q, 0.0)
    }
    fn entry_point(
        &self,
        q_prev: &Vector3<f64>,
        q_now: &Vector3<f64>,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        Instrument3::entry_point(self, q_prev, q_now)
    }
    fn project_local(&self, q: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        Instrument3::project_local(self, q)
    }
    fn vertices_local(&self) -> Vec<Vector3<f64>> {
        self.vertices.clone()
    }
    fn to_json(&self) -> serde_json::Value {
        Instrument3::to_json(self)
    }
}
