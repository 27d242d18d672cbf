//! ROS 2 bags of trials and scenes: a [`ScenarioObserver`] that turns every
//! step of a [`World`] into a [`SimFrame`] for the one bag writer
//! ([`BagRecorder`], the same one the grasp uses).
//!
//! Frames (REP 103/105, z up):
//! - `world`: fixed. `object`: the object's own coordinates, on
//!   `/tf_static`. A 3D object's coordinates are the world's (identity). A
//!   2D object lies in the world's x–z plane: the object frame is the world
//!   turned by +90° about x, so a 2D point (x, y) is (x, y, 0) in `object`
//!   and (x, 0, y) in `world` (the 2D vertical y is the world's z).
//! - one frame per instrument, named as the instrument, child of `object`,
//!   on `/tf` every step from the instrument's pose (`p_WI`, `R_WI`; 2D: the
//!   in-plane angle about the object's z). Instruments are rigid bodies on
//!   paths, not joints: there is no `/joint_states`.
//!
//! Topics, every step (stamps = simulation time): `/clock`, `/tf`,
//! `/rheograsp/contact/<instrument>` (WrenchStamped in the instrument's
//! frame: the force on the instrument from the object and its moment about
//! the instrument's origin, i.e. minus what forces.csv lists for the
//! instrument on the object, rotated into the instrument frame),
//! `/rheograsp/contact/pusher` for a trial (object frame, force on the
//! pusher from the object; zero after the release) and
//! `/rheograsp/support_wrench` when the bottom is fixed (object frame, what a
//! force plate under the object reads: minus the bottom's force on the
//! object). The pusher and support carry forces only (the solver reports
//! the sum of their reactions, not the moment): their torque is 0.
//! Only on steps where the scenario samples its series (every
//! `sample_interval`, plus the first and last): `/rheograsp/mesh`
//! (TRIANGLE_LIST: the 2D triangles in the object plane, the 3D boundary
//! faces) and `/rheograsp/nodes` (PointCloud2 with the contact flag: nodes
//! touching an instrument, or pushed by the trial's pusher).

use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};

use super::record::{
    BagRecorder, FramePose, JointSample, LinkWrench, RecordError, RecorderOptions, SimFrame,
};
use crate::contact::shape::ContactShape;
use crate::grasp::surface::boundary_facets;
use crate::scenario::observe::{ScenarioObserver, StepView};
use crate::world::{Dim, DimOps, World};

/// Name of the object frame.
pub const OBJECT_FRAME: &str = "object";

/// The pose of the object frame in the world for a `D`-dimensional object
/// (see the module docs).
pub fn object_frame_pose(dimension: usize) -> FramePose {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    FramePose {
        parent: "world".into(),
        child: OBJECT_FRAME.into(),
        translation: [0.0; 3],
        rotation_xyzw: if dimension == 2 {
            [h, 0.0, 0.0, h]
        } else {
            [0.0, 0.0, 0.0, 1.0]
        },
    }
}

fn to3<const D: usize>(v: &nalgebra::SVector<f64, D>) -> [f64; 3] {
    std::array::from_fn(|k| if k < D { v[k] } else { 0.0 })
}

/// Records a trial or scene into a ROS 2 bag (see the module docs).
pub struct ScenarioBag {
    recorder: Option<BagRecorder>,
    error: Option<RecordError>,
    wrote_static: bool,
    had_pusher: bool,
    /// 3D boundary faces (computed once; a 3D mesh is not remeshed).
    faces: Option<Vec<[usize; 3]>>,
}

impl ScenarioBag {
    /// Starts a bag at `dir` (must not exist).
    pub fn create(dir: &Path) -> Result<Self, RecordError> {
        let options = RecorderOptions {
            object_frame: Some(OBJECT_FRAME.into()),
            ..RecorderOptions::default()
        };
        Ok(ScenarioBag {
            recorder: Some(BagRecorder::create(dir, options)?),
            error: None,
            wrote_static: false,
            had_pusher: false,
            faces: None,
        })
    }

    /// Finishes the bag and returns its folder, or the first error met
    /// while recording (the partial bag is removed then).
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        let rec = self.recorder.take().expect("finished once");
        match self.error.take() {
            Some(e) => Err(e),
            None => rec.finish(),
        }
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> u64 {
        self.recorder.as_ref().map_or(0, |r| r.frames())
    }

    fn record<const D: usize>(&mut self, v: &StepView<'_, D>) -> Result<(), RecordError>
    where
        Dim<D>: DimOps<D>,
    {
        let world: &World<D> = v.world;
        let t = world.time();
        let rec = self.recorder.as_mut().expect("recording");
        if !self.wrote_static {
            rec.write_static_transforms(t, &[object_frame_pose(D)])?;
            self.wrote_static = true;
        }
        let mut transforms = Vec::new();
        let mut wrenches = Vec::new();
        for (i, inst) in world.instruments().iter().enumerate() {
            let pose = world.pose(i, t);
            let q = UnitQuaternion::from_scaled_axis(pose.rot);
            let name = inst.name().to_string();
            transforms.push(FramePose {
                parent: OBJECT_FRAME.into(),
                child: name.clone(),
                translation: to3(&pose.p_WI),
                rotation_xyzw: [q.i, q.j, q.k, q.w],
            });
            let (f, m) = v
                .out
                .and_then(|o| o.wrenches.get(i))
                .map(|w| (Vector3::from(to3(&w.force)), w.moment))
                .unwrap_or((Vector3::zeros(), Vector3::zeros()));
            let r_iw = q.inverse();
            wrenches.push(LinkWrench {
                link: name.clone(),
                frame_id: name,
                force: (r_iw * -f).into(),
                torque: (r_iw * -m).into(),
            });
        }
        let group_force = |name: &str| -> Option<[f64; 3]> {
            let g = world.group(name)?;
            let f = v.out.and_then(|o| o.group_forces.get(g));
            Some(std::array::from_fn(|k| {
                f.and_then(|f| f.get(k)).map_or(0.0, |x| -x)
            }))
        };
        let pushing = !v.pushed_nodes.is_empty();
        if pushing || self.had_pusher {
            self.had_pusher = true;
            wrenches.push(LinkWrench {
                link: "pusher".into(),
                frame_id: OBJECT_FRAME.into(),
                force: group_force("pusher").unwrap_or([0.0; 3]),
                torque: [0.0; 3],
            });
        }
        let support = group_force("bottom").map(|f| [f[0], f[1], f[2], 0.0, 0.0, 0.0]);
        let (nodes, contact, tris) = if v.sampled {
            let nodes: Vec<[f64; 3]> = world.positions().iter().map(to3).collect();
            let mut contact = vec![false; nodes.len()];
            for c in world.contacts() {
                if let Some(x) = contact.get_mut(c.node) {
                    *x = true;
                }
            }
            if pushing {
                for &n in v.pushed_nodes {
                    if let Some(x) = contact.get_mut(n) {
                        *x = true;
                    }
                }
            }
            let mesh = &world.model().mesh;
            let tris: Vec<[usize; 3]> = if D == 2 {
                mesh.element_iter().map(|e| [e[0], e[1], e[2]]).collect()
            } else {
                self.faces
                    .get_or_insert_with(|| {
                        boundary_facets(mesh)
                            .iter()
                            .map(|f| [f[0], f[1], f[2]])
                            .collect()
                    })
                    .clone()
            };
            (nodes, contact, tris)
        } else {
            (Vec::new(), Vec::new(), Vec::new())
        };
        rec.record(&SimFrame {
            t,
            node_positions: &nodes,
            node_contact: &contact,
            surface_triangles: &tris,
            wrenches: &wrenches,
            support_wrench: support,
            joints: &JointSample::default(),
            transforms: &transforms,
        })
    }
}

impl<const D: usize> ScenarioObserver<D> for ScenarioBag
where
    Dim<D>: DimOps<D>,
{
    fn observe(&mut self, view: &StepView<'_, D>) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.record(view) {
            self.error = Some(e);
        }
    }
}
