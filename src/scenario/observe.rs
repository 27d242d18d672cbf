//! A hook for recording a scenario step by step (a ROS 2 bag, see
//! [`crate::ros::scenario`]): the protocol and scene loops hand every step's
//! end state to a [`ScenarioObserver`], before any event of that step is
//! acted on (so the trial's pusher is still there in its release step).
//!
//! An observer cannot stop the run: a recorder keeps its first error and
//! reports it when it is finished, and the caller discards the run's
//! recording then.

use crate::world::{Dim, DimOps, StepOutput, World};

/// What an observer sees of one step.
pub struct StepView<'a, const D: usize>
where
    Dim<D>: DimOps<D>,
{
    /// The world at the end of the step (or at t = 0 before the first).
    pub world: &'a World<D>,
    /// The step's output; `None` for the initial state (no forces yet).
    pub out: Option<&'a StepOutput<D>>,
    /// Nodes driven by the kinematic group `"pusher"` while it is active
    /// (the trial's push–hold, its release step included; empty after the
    /// release and in scenes).
    pub pushed_nodes: &'a [usize],
    /// True when the scenario's series got a sample in this step (and for
    /// the initial state and the last step).
    pub sampled: bool,
}

/// Receives every step of a scenario.
pub trait ScenarioObserver<const D: usize>
where
    Dim<D>: DimOps<D>,
{
    fn observe(&mut self, view: &StepView<'_, D>);
}

/// No observer.
impl<const D: usize> ScenarioObserver<D> for ()
where
    Dim<D>: DimOps<D>,
{
    fn observe(&mut self, _view: &StepView<'_, D>) {}
}
