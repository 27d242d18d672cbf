//! Dual-moduli viscous element (thesis section 2.5, Eqs. 2.30, 2.31, Fig. 2.9a)
//! and the 1D parallel five-element model with two dual-moduli dashpots on
//! its Maxwell branches (Fig. 2.9b).
//!
//! The dual-moduli element obeys σ = (κ α + c) ε̇ (Eq. 2.30) with κ = +1 while
//! the switching criterion holds (loading: in contact / operation running)
//! and κ = −1 otherwise (Eq. 2.31). Its two viscous moduli are
//! c_load = c + α and c_unload = c − α (Eq. 5.7); both must be positive, i.e.
//! c − α > 0 and c + α > 0 (α may be negative).
//!
//! The five-element model has branches (E1, c1 + κα1), (E2, c2 + κα2) and a
//! plain dashpot c3 in parallel: a [`ParallelType1`] with n = 2 whose branch
//! viscosities switch at release. Before release it is identical to the
//! single-moduli model with c_load; the switch changes only the recovery and
//! hence the residual strain (see [`super::closed_form`]).

use super::elements::{Maxwell, Viscous};
use super::generalized::ParallelType1;
use super::response::{
    piecewise_response, recover_type1, step_state, BranchSet, ParallelState, StrainHistory,
};
use super::{check_positive, RheologyError};
use serde::{Deserialize, Serialize};

/// Switch function κ of Eq. 2.31.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kappa {
    /// κ = +1: the criterion holds (loading; in contact; before release).
    Load,
    /// κ = −1: the criterion fails (unloading; recovery after release).
    Unload,
}

impl Kappa {
    /// The numeric value +1 or −1.
    pub fn value(self) -> f64 {
        match self {
            Kappa::Load => 1.0,
            Kappa::Unload => -1.0,
        }
    }
}

/// Dual-moduli viscous element σ = (κα + c) ε̇ (Eq. 2.30).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DualModuliViscous {
    c: f64,
    alpha: f64,
}

impl DualModuliViscous {
    /// Element with mean modulus `c` (Pa·s) and switching amplitude `alpha`
    /// (Pa·s); both finite with c − α > 0 and c + α > 0.
    pub fn new(c: f64, alpha: f64) -> Result<Self, RheologyError> {
        Self::named("c/alpha", c, alpha)
    }

    fn named(name: &str, c: f64, alpha: f64) -> Result<Self, RheologyError> {
        if c.is_finite() && alpha.is_finite() && c - alpha > 0.0 && c + alpha > 0.0 {
            Ok(Self { c, alpha })
        } else {
            Err(RheologyError::DualModuli {
                name: name.to_string(),
                c,
                alpha,
            })
        }
    }

    /// Element from its loading and unloading moduli (Pa·s, finite, > 0):
    /// c = (c_load + c_unload)/2, α = (c_load − c_unload)/2 (Eq. 5.7).
    pub fn from_load_unload(c_load: f64, c_unload: f64) -> Result<Self, RheologyError> {
        check_positive("DualModuliViscous", "c_load", c_load)?;
        check_positive("DualModuliViscous", "c_unload", c_unload)?;
        Self::new(0.5 * (c_load + c_unload), 0.5 * (c_load - c_unload))
    }

    /// Mean modulus c (Pa·s).
    pub fn c(&self) -> f64 {
        self.c
    }
    /// Switching amplitude α (Pa·s).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// Viscous modulus κα + c (Pa·s) for switch state `kappa`.
    pub fn modulus(&self, kappa: Kappa) -> f64 {
        kappa.value() * self.alpha + self.c
    }
    /// Stress σ = (κα + c) ε̇ (Pa) at strain rate `strain_rate` (1/s), Eq. 2.30.
    pub fn stress(&self, kappa: Kappa, strain_rate: f64) -> f64 {
        self.modulus(kappa) * strain_rate
    }
    /// The plain viscous element this element acts as for `kappa`.
    pub fn element(&self, kappa: Kappa) -> Result<Viscous, RheologyError> {
        Viscous::new(self.modulus(kappa))
    }
}

/// Parameters of the 1D parallel five-element model with two dual-moduli
/// dashpots (Fig. 2.9b). The default is thesis Table 6.13, material 1
/// (c3 = 100 Pa·s as in all estimations of chapter 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FiveElementParams {
    /// Young's modulus of branch 1 (Pa), finite, > 0. Default 1.3468e4.
    pub e1: f64,
    /// Young's modulus of branch 2 (Pa), finite, > 0. Default 2.4695e4.
    pub e2: f64,
    /// Mean viscous modulus of branch 1 (Pa·s), finite, c1 > |α1|. Default 1.4820e7.
    pub c1: f64,
    /// Mean viscous modulus of branch 2 (Pa·s), finite, c2 > |α2|. Default 5.3855e4.
    pub c2: f64,
    /// Viscous modulus of the parallel dashpot (Pa·s), finite, > 0; not switched. Default 100.
    pub c3: f64,
    /// Switching amplitude of branch 1 (Pa·s), finite, |α1| < c1. Default 1.4811e7.
    pub alpha1: f64,
    /// Switching amplitude of branch 2 (Pa·s), finite, |α2| < c2. Default 1.8527e4.
    pub alpha2: f64,
}

impl Default for FiveElementParams {
    fn default() -> Self {
        Self {
            e1: 1.3468e4,
            e2: 2.4695e4,
            c1: 1.4820e7,
            c2: 5.3855e4,
            c3: 100.0,
            alpha1: 1.4811e7,
            alpha2: 1.8527e4,
        }
    }
}

impl FiveElementParams {
    /// Parameters from loading and unloading moduli (Eq. 5.7): c_i + α_i =
    /// c_i^load, c_i − α_i = c_i^unload (all Pa·s).
    pub fn from_load_unload(
        e1: f64,
        e2: f64,
        c1_load: f64,
        c1_unload: f64,
        c2_load: f64,
        c2_unload: f64,
        c3: f64,
    ) -> Self {
        Self {
            e1,
            e2,
            c1: 0.5 * (c1_load + c1_unload),
            c2: 0.5 * (c2_load + c2_unload),
            c3,
            alpha1: 0.5 * (c1_load - c1_unload),
            alpha2: 0.5 * (c2_load - c2_unload),
        }
    }

    /// Single-moduli parameters (α1 = α2 = 0).
    pub fn single(e1: f64, e2: f64, c1: f64, c2: f64, c3: f64) -> Self {
        Self {
            e1,
            e2,
            c1,
            c2,
            c3,
            alpha1: 0.0,
            alpha2: 0.0,
        }
    }

    /// Check every field (see the field docs).
    pub fn validate(&self) -> Result<(), RheologyError> {
        check_positive("FiveElementParams", "e1", self.e1)?;
        check_positive("FiveElementParams", "e2", self.e2)?;
        check_positive("FiveElementParams", "c3", self.c3)?;
        DualModuliViscous::named("FiveElementParams.c1/alpha1", self.c1, self.alpha1)?;
        DualModuliViscous::named("FiveElementParams.c2/alpha2", self.c2, self.alpha2)?;
        Ok(())
    }
}

/// The 1D parallel five-element model with two dual-moduli viscous elements
/// (Fig. 2.9b). Moduli: loading (κ = +1) before release, unloading (κ = −1)
/// after it.
#[derive(Debug, Clone, PartialEq)]
pub struct FiveElement1d {
    params: FiveElementParams,
    load: ParallelType1,
    unload: ParallelType1,
}

impl FiveElement1d {
    /// Model from validated parameters.
    pub fn new(params: FiveElementParams) -> Result<Self, RheologyError> {
        params.validate()?;
        let d1 = DualModuliViscous::new(params.c1, params.alpha1)?;
        let d2 = DualModuliViscous::new(params.c2, params.alpha2)?;
        let build = |k: Kappa| -> Result<ParallelType1, RheologyError> {
            Ok(ParallelType1::new(
                vec![
                    Maxwell::new(params.e1, d1.modulus(k))?,
                    Maxwell::new(params.e2, d2.modulus(k))?,
                ],
                Viscous::new(params.c3)?,
            ))
        };
        Ok(Self {
            params,
            load: build(Kappa::Load)?,
            unload: build(Kappa::Unload)?,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &FiveElementParams {
        &self.params
    }

    /// The single-moduli parallel type 1 model the element acts as for
    /// `kappa`: branches (E_i, c_i + κα_i), dashpot c3.
    pub fn model(&self, kappa: Kappa) -> &ParallelType1 {
        match kappa {
            Kappa::Load => &self.load,
            Kappa::Unload => &self.unload,
        }
    }

    /// Stress (Pa) of the push (rate `p` 1/s for `t_p` s) and hold protocol at
    /// time `t` (s), with loading moduli (Eqs. 2.20, 2.21):
    /// Σ_i c_i^load p (1 − e^{−E_i t/c_i^load}) + c3 p while pushing,
    /// Σ_i c_i^load p (1 − e^{−E_i t_p/c_i^load}) e^{−E_i (t−t_p)/c_i^load} while holding.
    /// 0 for t < 0, NaN if t_p < 0.
    pub fn push_hold_stress(&self, p: f64, t_p: f64, t: f64) -> f64 {
        self.load.push_hold_stress(p, t_p, t)
    }

    /// Closed-form state (strain and the two branch stresses) at time `t` (s)
    /// of the push–hold protocol (loading moduli).
    pub fn push_hold_state(&self, p: f64, t_p: f64, t: f64) -> ParallelState {
        self.load.push_hold_state(p, t_p, t)
    }

    /// ∫₀^{t_p+t_h} σ dt (Pa·s), loading moduli, closed form.
    pub fn stress_integral(&self, p: f64, t_p: f64, t_h: f64) -> Result<f64, RheologyError> {
        self.load.stress_integral(p, t_p, t_h)
    }

    /// Residual strain ε(∞) after push (rate `p` 1/s, `t_p` s), hold (`t_h`
    /// s) and release. Without switching it is Eq. 2.27 with the loading
    /// moduli; with `switch_at_release` the branch moduli become
    /// c_i^unload = c_i − α_i at release and
    /// ε(∞) = ε_r − Σ_i (c_i^unload/E_i) σ_i(t_r) / (c_1^unload + c_2^unload + c3),
    /// ε_r = p t_p, σ_i(t_r) from Eq. 2.21 at t_r = t_p + t_h.
    pub fn residual_strain(
        &self,
        p: f64,
        t_p: f64,
        t_h: f64,
        switch_at_release: bool,
    ) -> Result<f64, RheologyError> {
        if !switch_at_release {
            return self.load.residual_strain(p, t_p, t_h);
        }
        super::closed_form::check_protocol(p, t_p, t_h)?;
        let state = self.load.push_hold_state(p, t_p, t_p + t_h);
        self.unload.residual_strain_after_release(&state)
    }

    /// Exact step of `state` over `h` (s, ≥ 0) at constant `strain_rate`
    /// (1/s) with the moduli of `kappa` (exponential update of each Maxwell
    /// branch, σ(t+h) = e^{−h/τ} σ + E τ (1 − e^{−h/τ}) ε̇, τ = c_κ/E); returns
    /// the total stress σ1 + σ2 + c3 ε̇ (Pa) at the end of the step.
    pub fn step(
        &self,
        state: &mut ParallelState,
        strain_rate: f64,
        h: f64,
        kappa: Kappa,
    ) -> Result<f64, RheologyError> {
        step_state(
            &BranchSet::of_type1(self.model(kappa)),
            state,
            strain_rate,
            h,
        )
    }

    /// Stress (Pa) at every knot of a piecewise-linear strain history from a
    /// relaxed start, exact. κ = +1 before `switch_time` (s) and −1 from then
    /// on (`None`: never switch). Entry 0 is σ(t_0⁺); entry k ≥ 1 is the left
    /// limit σ(t_k⁻).
    pub fn stress_response(&self, history: &StrainHistory, switch_time: Option<f64>) -> Vec<f64> {
        piecewise_response(
            history,
            &BranchSet::of_type1(&self.load),
            &BranchSet::of_type1(&self.unload),
            switch_time,
        )
    }

    /// State after stress-free recovery for `t` (s, ≥ 0) from `state`, with
    /// the moduli of `kappa` (normally [`Kappa::Unload`]); exact.
    pub fn recover(
        &self,
        state: &ParallelState,
        t: f64,
        kappa: Kappa,
    ) -> Result<ParallelState, RheologyError> {
        recover_type1(&BranchSet::of_type1(self.model(kappa)), state, t)
    }
}
