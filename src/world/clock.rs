//! The one clock of every scenario: phase events, the step ladder after
//! events, the τ-based step cap, output sampling.
//!
//! * **Events** are times the steps land on exactly (phase boundaries,
//!   waypoint times, snapshot instants, the end).
//! * **Step ladder**: after a restart (start, or an event that changes the
//!   loading, e.g. end of push, release) the step is `dt_min` and doubles
//!   every two steps up to the cap.
//! * **Step cap** h_max: the configured `dt`, or min(0.2 s, τ_min/10) with
//!   τ = c/E of the active branches ([`tau_cap`]); it changes with κ.
//! * **Sampling**: output samples every `interval` by linear interpolation
//!   between step ends ([`Sampler`]).

use crate::fem::FeModel;
use crate::material::Kappa;

/// min(0.2, τ_min/10) over the branches of every material of `model` at κ
/// (s): the default step cap of the implicit integrator.
pub fn tau_cap<const D: usize>(model: &FeModel<D>, kappa: Kappa) -> f64 {
    let tau_min = model
        .materials
        .iter()
        .flat_map(|m| {
            let e = m.branch_moduli();
            let c = m.branch_viscosities(kappa);
            [c[0] / e[0], c[1] / e[1]]
        })
        .fold(f64::INFINITY, f64::min);
    (tau_min / 10.0).min(0.2)
}

/// One planned step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStep {
    /// Step length (s).
    pub h: f64,
    /// The event the step lands on, if any (then the step ends exactly
    /// there: pass it as [`super::StepInputs::t_end`]).
    pub lands_on: Option<f64>,
}

/// Events, step ladder and step cap.
#[derive(Debug, Clone)]
pub struct Clock {
    events: Vec<f64>,
    idx: usize,
    t_end: f64,
    dt_min: f64,
    h_cur: f64,
    h_max: f64,
    since_growth: usize,
    ladder: bool,
}

impl Clock {
    /// A clock from 0 to `t_end` landing on `events` (those outside
    /// (0, t_end) are dropped; t_end is added). `ladder`: restart at
    /// `dt_min` and double every two steps (implicit) or always step `h_max`
    /// (explicit).
    pub fn new(
        t_end: f64,
        events: impl IntoIterator<Item = f64>,
        dt_min: f64,
        h_max: f64,
        ladder: bool,
    ) -> Self {
        let mut ev: Vec<f64> = events
            .into_iter()
            .filter(|&t| t > 0.0 && t < t_end)
            .collect();
        ev.push(t_end);
        ev.sort_by(|a, b| a.total_cmp(b));
        ev.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        Self {
            events: ev,
            idx: 0,
            t_end,
            dt_min,
            h_cur: dt_min,
            h_max,
            since_growth: 0,
            ladder,
        }
    }

    pub fn t_end(&self) -> f64 {
        self.t_end
    }

    /// True once `t` has reached the end.
    pub fn done(&self, t: f64) -> bool {
        t >= self.t_end - 1e-12
    }

    /// Sets the step cap (s).
    pub fn set_h_max(&mut self, h_max: f64) {
        self.h_max = h_max;
    }

    pub fn h_max(&self) -> f64 {
        self.h_max
    }

    /// Restarts the ladder at `dt_min`.
    pub fn restart_ladder(&mut self) {
        self.h_cur = self.dt_min;
    }

    /// The next step from time `t`: the ladder/cap step, shortened to land on
    /// the next event (and kept bit-identical when the event is one step away
    /// up to rounding, so factorizations keyed by h are reused).
    pub fn plan(&self, t: f64) -> PlannedStep {
        let next_event = self.events[self.idx];
        let h_try = if self.ladder {
            self.h_cur.min(self.h_max)
        } else {
            self.h_max
        };
        let remaining = next_event - t;
        // Snap window: a step that ends within SNAP·h of the event lands on
        // it (with the nominal h, the end time passed as `t_end`). Times are
        // sums of many steps, so they drift from the events by rounding
        // (≈ 6e-10 s after 21,000 steps of 10 ms at t ≈ 211 s); a window
        // narrower than that drift left a step ending just short of the
        // event and then a step of ~1e-10 s, whose backward-Euler solve
        // upsets contacts (found by the 3D energy balance test).
        const SNAP: f64 = 1e-6;
        let h = if (remaining - h_try).abs() <= SNAP * h_try {
            h_try
        } else if remaining < h_try * (1.0 + 1e-3) {
            // short of the event, or so little beyond one step that the
            // next would be a sliver: end on it (≤ 0.1 % over the cap)
            remaining
        } else {
            h_try
        };
        let t1 = t + h;
        let lands = (t1 - next_event).abs() <= SNAP * h.max(1e-12) || t1 >= next_event;
        PlannedStep {
            h,
            lands_on: lands.then_some(next_event),
        }
    }

    /// After a step: grows the ladder and moves past the event the step
    /// landed on (returned).
    pub fn advance(&mut self, step: &PlannedStep) -> Option<f64> {
        if self.ladder {
            self.since_growth += 1;
            if self.since_growth >= 2 && self.h_cur < self.h_max {
                self.h_cur = (2.0 * self.h_cur).min(self.h_max);
                self.since_growth = 0;
            }
        }
        let te = step.lands_on?;
        self.idx = (self.idx + 1).min(self.events.len() - 1);
        Some(te)
    }
}

/// Output samples every `interval` from 0, by linear interpolation between
/// step ends.
#[derive(Debug, Clone)]
pub struct Sampler {
    interval: f64,
    next: usize,
    prev_t: f64,
    t_end: f64,
}

impl Sampler {
    /// A sampler whose sample at t = 0 the caller records itself.
    pub fn new(interval: f64, t_end: f64) -> Self {
        Self {
            interval,
            next: 1,
            prev_t: 0.0,
            t_end,
        }
    }

    /// The samples (t_s, w) due in (prev step end, `t`]: the value at t_s is
    /// prev + w (now − prev). Call once per step with the step's end time.
    pub fn due(&mut self, t: f64) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        loop {
            let ts = self.next as f64 * self.interval;
            if ts > t + 1e-12 || ts > self.t_end + 1e-12 {
                break;
            }
            let w = if t > self.prev_t {
                (ts - self.prev_t) / (t - self.prev_t)
            } else {
                1.0
            };
            out.push((ts, w));
            self.next += 1;
        }
        self.prev_t = t;
        out
    }

    /// Whether a final sample at t_end must be appended after the run, given
    /// the last sample time.
    pub fn needs_final(&self, last: Option<f64>) -> bool {
        last.is_some_and(|t| t < self.t_end - 1e-9)
    }
}

/// Linear interpolation of two rows.
pub fn lerp<const N: usize>(a: &[f64; N], b: &[f64; N], w: f64) -> [f64; N] {
    std::array::from_fn(|k| a[k] + w * (b[k] - a[k]))
}
