//! Joint trajectories sampled on the physics thread, as
//! joint_trajectory_controller does: from the state at activation to the
//! first point, then between points a cubic Hermite segment when both ends
//! give velocities, linear otherwise; after the last point its positions
//! are held.

/// One waypoint.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryPoint {
    /// Time from the trajectory start (s).
    pub time: f64,
    /// One position per joint of the trajectory (m or rad).
    pub positions: Vec<f64>,
    /// Optional velocities (m/s or rad/s).
    pub velocities: Option<Vec<f64>>,
}

/// A validated trajectory over some joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Joint indices (into the simulation's joint names).
    pub joints: Vec<usize>,
    /// Points, strictly increasing in time.
    pub points: Vec<TrajectoryPoint>,
}

impl Trajectory {
    /// Time of the last point (s).
    pub fn duration(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.time)
    }

    /// Positions at `t` seconds after the start, given the joint positions
    /// `q0` (one per trajectory joint) when it started.
    pub fn sample(&self, q0: &[f64], t: f64, out: &mut [f64]) {
        let n = self.joints.len();
        let first = &self.points[0];
        if t >= self.duration() {
            out[..n].copy_from_slice(&self.points.last().expect("non-empty").positions);
            return;
        }
        // Segment [a, b] containing t; before the first point the segment
        // starts at the activation state (t = 0, zero velocity).
        let (a, b) = if t < first.time {
            (
                Seg {
                    t: 0.0,
                    q: q0,
                    v: None,
                },
                Seg::of(first),
            )
        } else {
            let k = self.points.partition_point(|p| p.time <= t);
            (Seg::of(&self.points[k - 1]), Seg::of(&self.points[k]))
        };
        let (ta, qa, va, tb, qb, vb) = (a.t, a.q, a.v, b.t, b.q, b.v);
        let dt = tb - ta;
        let s = if dt > 0.0 { (t - ta) / dt } else { 1.0 };
        for j in 0..n {
            out[j] = match (va, vb) {
                (Some(va), Some(vb)) => hermite(qa[j], va[j], qb[j], vb[j], dt, s),
                // zero start velocity at activation with a velocity at the
                // first point: Hermite with v_a = 0
                (None, Some(vb)) if t < first.time => hermite(qa[j], 0.0, qb[j], vb[j], dt, s),
                _ => qa[j] + (qb[j] - qa[j]) * s,
            };
        }
    }
}

/// One end of an interpolation segment.
struct Seg<'a> {
    t: f64,
    q: &'a [f64],
    v: Option<&'a [f64]>,
}

impl<'a> Seg<'a> {
    fn of(p: &'a TrajectoryPoint) -> Self {
        Seg {
            t: p.time,
            q: &p.positions,
            v: p.velocities.as_deref(),
        }
    }
}

/// Cubic Hermite interpolation at `s ∈ [0, 1]` of a segment of length `dt`.
fn hermite(qa: f64, va: f64, qb: f64, vb: f64, dt: f64, s: f64) -> f64 {
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    h00 * qa + h10 * dt * va + h01 * qb + h11 * dt * vb
}
