//! The optimised paths of the implicit solver against references computed
//! the slow way: modified Newton (tangent reused across iterations and
//! steps) against full Newton, the condensed Cholesky path against the full
//! KKT LU, a bounded factorization cache against an unbounded one, a solver
//! moved to another thread against one that stays, and the Newton fields of
//! the step report.

use rheograsp::fem::{
    ConstraintSet, FeModel, ImplicitSolver, NewtonOptions, State, StepReport, StrainMeasure,
    Trajectory,
};
use rheograsp::material::{FiveElement, MaterialPresets};
use rheograsp::scenario::study::slab_3d;

fn sweets1() -> FiveElement {
    MaterialPresets::shipped()
        .get("sweets-1-dual")
        .unwrap()
        .params
}

/// A small slab (24 tetrahedra per cell layer) with the given strain measure.
fn model(strain: StrainMeasure) -> FeModel<3> {
    slab_3d([0.02, 0.01, 0.03], 0.006, [2, 1, 3], sweets1(), strain).unwrap()
}

/// Bottom fixed; top pressed down 3 mm and sheared 8 mm sideways in 1 s (a
/// large rotation of the elements), then held. With `kkt`, each row gets a
/// second term with coefficient 0, which leaves the physics unchanged but
/// forces the full KKT LU instead of the condensed Cholesky path.
fn constraints(m: &FeModel<3>, kkt: bool) -> ConstraintSet {
    let mut cons = ConstraintSet::new();
    let gb = cons.group("bottom");
    let gp = cons.group("top");
    let n = m.n_dofs();
    let row = |cons: &mut ConstraintSet, d: usize, t: Trajectory, g: usize| {
        if kkt {
            cons.push(vec![(d, 1.0), ((d + 1) % n, 0.0)], t, g);
        } else {
            cons.prescribe(d, t, g);
        }
    };
    for &node in m.mesh.node_set("bottom") {
        for k in 0..3 {
            row(&mut cons, node * 3 + k, Trajectory::constant(0.0), gb);
        }
    }
    for &node in m.mesh.node_set("top") {
        row(
            &mut cons,
            node * 3,
            Trajectory::ramp_hold(0.0, 0.008, 0.0, 1.0),
            gp,
        );
        row(&mut cons, node * 3 + 1, Trajectory::constant(0.0), gp);
        row(
            &mut cons,
            node * 3 + 2,
            Trajectory::ramp_hold(0.0, -0.003, 0.0, 1.0),
            gp,
        );
    }
    cons
}

/// A step ladder like the trials' (doubling from 1 ms), then steady steps.
fn step_sizes() -> Vec<f64> {
    let mut hs = vec![1e-3, 1e-3, 2e-3, 2e-3, 4e-3, 4e-3, 8e-3, 8e-3];
    hs.extend(std::iter::repeat_n(0.02, 30));
    hs.extend(std::iter::repeat_n(0.05, 20));
    hs
}

fn run(
    m: &FeModel<3>,
    cons: &ConstraintSet,
    solver: &mut ImplicitSolver,
    hs: &[f64],
    st: &mut State,
) -> Vec<StepReport> {
    let f = vec![0.0; m.n_dofs()];
    hs.iter()
        .map(|&h| {
            let (next, rep) = solver.step(m, cons, st, h, &f).unwrap();
            *st = next;
            rep
        })
        .collect()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn rest(m: &FeModel<3>) -> State {
    State::rest(m.n_dofs(), m.n_elements(), FeModel::<3>::NV)
}

/// The 4 × 2 × 2-cell slab of the constraint-set tests, with its bottom
/// and top node sets.
fn contact_slab() -> (FeModel<3>, Vec<usize>, Vec<usize>) {
    let m = slab_3d(
        [0.02, 0.01, 0.02],
        0.005,
        [4, 2, 2],
        sweets1(),
        StrainMeasure::Cauchy,
    )
    .unwrap();
    let bottom = m.mesh.node_set("bottom").to_vec();
    let top = m.mesh.node_set("top").to_vec();
    (m, bottom, top)
}

/// A small downward load (−1 mN) on every z dof of `n` dofs.
fn small_gravity(n: usize) -> Vec<f64> {
    (0..n)
        .map(|d| if d % 3 == 2 { -1e-3 } else { 0.0 })
        .collect()
}

/// Bottom nodes fixed; `contact` nodes held sideways with their vertical
/// displacement following `z` (a contact-like constraint set).
fn contact_constraints(bottom: &[usize], contact: &[usize], z: Trajectory) -> ConstraintSet {
    let mut cons = ConstraintSet::new();
    let gb = cons.group("bottom");
    let gc = cons.group("contact");
    for &nd in bottom {
        for k in 0..3 {
            cons.prescribe(nd * 3 + k, Trajectory::constant(0.0), gb);
        }
    }
    for &nd in contact {
        cons.prescribe(nd * 3, Trajectory::constant(0.0), gc);
        cons.prescribe(nd * 3 + 1, Trajectory::constant(0.0), gc);
        cons.prescribe(nd * 3 + 2, z.clone(), gc);
    }
    cons
}

/// Full Newton (fresh tangent every iteration, no chord iterations) is the
/// reference; modified Newton with the same tight tolerance must agree to
/// 1e-9 relative in displacements, branch stresses and constraint forces
/// while factorizing fewer tangents, and the default tolerance (1e-7) must
/// stay within 1e-5 relative of the reference.
#[test]
fn modified_newton_matches_full_newton() {
    for strain in [StrainMeasure::Corotational, StrainMeasure::Green] {
        let m = model(strain);
        let cons = constraints(&m, false);
        let hs = step_sizes();
        let tight = NewtonOptions {
            rtol: 1e-12,
            atol_rel: 1e-15,
            ..NewtonOptions::default()
        };
        let mut full = ImplicitSolver::new();
        full.newton = NewtonOptions {
            chord_iter: 0,
            reuse_tangent: false,
            ..tight
        };
        let mut st_full = rest(&m);
        let rep_full = run(&m, &cons, &mut full, &hs, &mut st_full);

        let mut modified = ImplicitSolver::new();
        modified.newton = tight;
        let mut st_mod = rest(&m);
        let rep_mod = run(&m, &cons, &mut modified, &hs, &mut st_mod);

        let mut default = ImplicitSolver::new();
        let mut st_def = rest(&m);
        let rep_def = run(&m, &cons, &mut default, &hs, &mut st_def);

        for r in rep_full.iter().chain(&rep_mod).chain(&rep_def) {
            assert!(r.newton_converged, "{strain:?}: {r:?}");
        }
        let u_scale = max_abs(&st_full.u);
        let s_scale = max_abs(&st_full.branch);
        let l_full = &rep_full.last().unwrap().multipliers;
        let l_scale = max_abs(l_full);
        assert!(
            u_scale > 5e-3,
            "{strain:?}: the test must deform: {u_scale}"
        );
        let rel = |a: &State, l: &[f64]| {
            (
                max_diff(&a.u, &st_full.u) / u_scale,
                max_diff(&a.branch, &st_full.branch) / s_scale,
                max_diff(l, l_full) / l_scale,
            )
        };
        let d_mod = rel(&st_mod, &rep_mod.last().unwrap().multipliers);
        let d_def = rel(&st_def, &rep_def.last().unwrap().multipliers);
        println!(
            "{strain:?}: tangents full {} / modified {} / default {}; iterations {} / {} / {}; \
             rel. diff. (u, σ, ℓ) modified {d_mod:?}, default {d_def:?}",
            full.tangent_iterations,
            modified.tangent_iterations,
            default.tangent_iterations,
            full.newton_iterations,
            modified.newton_iterations,
            default.newton_iterations,
        );
        assert!(
            d_mod.0 < 1e-9 && d_mod.1 < 1e-9 && d_mod.2 < 1e-9,
            "{d_mod:?}"
        );
        assert!(
            d_def.0 < 1e-5 && d_def.1 < 1e-5 && d_def.2 < 1e-5,
            "{d_def:?}"
        );
        assert!(
            2 * modified.tangent_iterations < full.tangent_iterations,
            "reuse must save factorizations: {} vs {}",
            modified.tangent_iterations,
            full.tangent_iterations
        );
    }
}

/// The condensed Cholesky path and the full KKT LU solve the same system:
/// same displacements and constraint forces to round-off, for the linear
/// and a nonlinear measure.
#[test]
fn condensed_path_matches_kkt() {
    for strain in [StrainMeasure::Cauchy, StrainMeasure::Corotational] {
        let m = model(strain);
        let hs = step_sizes();
        let mut a = ImplicitSolver::new();
        a.newton.rtol = 1e-12;
        let mut st_a = rest(&m);
        let rep_a = run(&m, &constraints(&m, false), &mut a, &hs, &mut st_a);
        let mut b = ImplicitSolver::new();
        b.newton.rtol = 1e-12;
        let mut st_b = rest(&m);
        let rep_b = run(&m, &constraints(&m, true), &mut b, &hs, &mut st_b);
        let du = max_diff(&st_a.u, &st_b.u) / max_abs(&st_a.u);
        let la = &rep_a.last().unwrap().multipliers;
        let lb = &rep_b.last().unwrap().multipliers;
        let dl = max_diff(la, lb) / max_abs(la);
        println!("{strain:?}: condensed vs KKT: rel. diff. u {du:.2e}, ℓ {dl:.2e}");
        assert!(du < 1e-9 && dl < 1e-9, "{strain:?}: {du:e} {dl:e}");
    }
}

/// A cache bounded to (almost) nothing refactorizes more but gives bit-for-
/// bit the same result as the default cache, and holds no more than one
/// factorization at a time.
#[test]
fn bounded_cache_gives_the_same_result() {
    let m = model(StrainMeasure::Cauchy);
    let cons = constraints(&m, false);
    // alternate step sizes so that a cache is useful
    let hs: Vec<f64> = (0..40)
        .map(|i| if i % 2 == 0 { 0.01 } else { 0.02 })
        .collect();
    let mut big = ImplicitSolver::new();
    let mut st_big = rest(&m);
    let rep_big = run(&m, &cons, &mut big, &hs, &mut st_big);
    let mut one = ImplicitSolver::new();
    let mut st_one = rest(&m);
    run(&m, &cons, &mut one, &hs[..1], &mut st_one);
    let one_factor = one.cached_bytes();
    assert!(one_factor > 0);
    let mut small = ImplicitSolver::new();
    small.cache_bytes = 1;
    let mut st_small = rest(&m);
    let rep_small = run(&m, &cons, &mut small, &hs, &mut st_small);
    assert_eq!(st_big, st_small);
    assert_eq!(rep_big, {
        // the reports differ only in the factorization counts
        rep_small
            .iter()
            .zip(&rep_big)
            .map(|(s, b)| StepReport {
                factorizations: b.factorizations,
                ..s.clone()
            })
            .collect::<Vec<_>>()
    });
    assert_eq!(big.factorizations, 2);
    assert_eq!(small.factorizations, hs.len());
    assert!(small.cached_bytes() <= one_factor);
    assert_eq!(big.cached_bytes(), 2 * one_factor);
}

/// A solver, its caches and the state moved to another thread mid-run give
/// the same result as a run that stays on this thread (`ImplicitSolver` is
/// `Send`).
#[test]
fn solver_moved_to_another_thread_gives_the_same_result() {
    let m = model(StrainMeasure::Corotational);
    let cons = constraints(&m, false);
    let hs = step_sizes();
    let (first, second) = hs.split_at(hs.len() / 2);
    let mut stay = ImplicitSolver::new();
    let mut st_stay = rest(&m);
    run(&m, &cons, &mut stay, &hs, &mut st_stay);

    let mut moved = ImplicitSolver::new();
    let mut st = rest(&m);
    run(&m, &cons, &mut moved, first, &mut st);
    let second = second.to_vec();
    let (m2, cons2) = (m.clone(), cons.clone());
    let st_moved = std::thread::spawn(move || {
        let mut st = st;
        run(&m2, &cons2, &mut moved, &second, &mut st);
        st
    })
    .join()
    .unwrap();
    assert_eq!(st_stay, st_moved);
}

/// The report's Newton fields describe the returned iterate: with one
/// iteration allowed the step is not converged, its correction exceeds its
/// tolerance and its residual is large; full Newton with the consistent
/// (Green) tangent drives the residual at the returned state down
/// quadratically (each iteration gains more than the one before, until
/// round-off). (The co-rotational tangent holds R fixed, so there the
/// convergence is only linear.)
#[test]
fn report_residual_describes_the_returned_state() {
    let m = model(StrainMeasure::Green);
    let cons = constraints(&m, false);
    let f = vec![0.0; m.n_dofs()];
    // one large step from rest: strongly nonlinear
    let h = 0.5;
    let mut residuals = Vec::new();
    for max_iter in 1..=4 {
        let mut s = ImplicitSolver::new();
        s.newton = NewtonOptions {
            max_iter,
            chord_iter: 0,
            reuse_tangent: false,
            rtol: 1e-14,
            atol_rel: 1e-16,
            ..NewtonOptions::default()
        };
        let (_, rep) = s.step(&m, &cons, &rest(&m), h, &f).unwrap();
        assert_eq!(rep.newton_iterations, max_iter);
        assert!(!rep.newton_converged);
        assert!(rep.newton_correction > rep.newton_tolerance, "{rep:?}");
        assert!(rep.newton_residual.is_finite() && rep.newton_residual > 0.0);
        residuals.push(rep.newton_residual);
    }
    let force_scale = {
        let mut s = ImplicitSolver::new();
        let (_, rep) = s.step(&m, &cons, &rest(&m), h, &f).unwrap();
        assert!(rep.newton_converged);
        assert!(
            rep.newton_residual < 1e-6 * max_abs(&rep.multipliers),
            "{rep:?}"
        );
        max_abs(&rep.multipliers)
    };
    println!("residuals after 1..4 full Newton iterations: {residuals:?} (force scale {force_scale:.3e} N)");
    assert!(residuals[0] > 1e-3 * force_scale, "{residuals:?}");
    assert!(residuals[1] < 0.05 * residuals[0], "{residuals:?}");
    for k in 1..3 {
        // superlinear: every iteration gains more than the one before
        assert!(
            residuals[k + 1] / residuals[k] < residuals[k] / residuals[k - 1],
            "{residuals:?}"
        );
    }
}

/// `stable_structure` (one masked symbolic structure for every set of
/// prescribed dofs, sets near the last factorized one solved as a Schur
/// complement update of it) against the default condensed path, which
/// analyses and factorizes every set afresh: a contact-like sequence of
/// constraint sets on the Cauchy slab — the bottom fixed, top nodes
/// prescribed one after another, some released again, the rows pushed in a
/// different order each step, step sizes changing — gives the same
/// displacements, branch stresses and multipliers (per row) to 1e-9
/// relative, with fewer factorizations than constraint sets.
#[test]
fn stable_structure_with_updates_matches_condensed() {
    let (m, bottom, top) = contact_slab();
    let n = m.n_dofs();
    assert!(top.len() >= 12, "{} top nodes", top.len());
    // step i: the top nodes in contact (pressed down, held sideways)
    let hs = [
        1e-3, 1e-3, 2e-3, 2e-3, 2e-3, 4e-3, 4e-3, 4e-3, 4e-3, 4e-3, 4e-3, 4e-3,
    ];
    let touching = |i: usize| -> Vec<usize> {
        let k = (i + 1).min(top.len());
        let mut t: Vec<usize> = top[..k].to_vec();
        if i >= 9 {
            // two released again
            t.retain(|&nd| nd != top[1] && nd != top[3]);
        }
        if i % 2 == 1 {
            t.reverse();
        }
        t
    };
    let cons_at = |i: usize| -> ConstraintSet {
        let t1: f64 = hs[..=i].iter().sum();
        contact_constraints(&bottom, &touching(i), Trajectory::constant(-0.01 * t1))
    };
    let gravity = small_gravity(n);
    let mut reference = ImplicitSolver::new();
    let mut stable = ImplicitSolver::new();
    stable.stable_structure = true;
    // with 20: updates that add, updates that add and free (step 9), and
    // sets too far from the base, which become new bases (step 10)
    stable.max_update_rank = 20;
    let (mut st_r, mut st_s) = (rest(&m), rest(&m));
    for (i, &h) in hs.iter().enumerate() {
        let cons = cons_at(i);
        let (a, ra) = reference.step(&m, &cons, &st_r, h, &gravity).unwrap();
        let (b, rb) = stable.step(&m, &cons, &st_s, h, &gravity).unwrap();
        let du = max_diff(&a.u, &b.u) / max_abs(&a.u);
        let ds = max_diff(&a.branch, &b.branch) / max_abs(&a.branch);
        let dl = max_diff(&ra.multipliers, &rb.multipliers) / max_abs(&ra.multipliers);
        assert!(
            du < 1e-9 && ds < 1e-9 && dl < 1e-9,
            "step {i}: rel. diff. u {du:e}, σ {ds:e}, ℓ {dl:e}"
        );
        (st_r, st_s) = (a, b);
    }
    println!(
        "{} constraint sets: factorizations condensed {}, stable structure {}",
        hs.len(),
        reference.factorizations,
        stable.factorizations
    );
    assert!(max_abs(&st_r.u) > 1e-5, "the test must deform");
    assert!(
        stable.factorizations < reference.factorizations,
        "updates must save factorizations: {} vs {}",
        stable.factorizations,
        reference.factorizations
    );
}

/// The step ladder replayed after an event (dt_min, 2 dt_min, …, the cap,
/// as after every phase change of a trial) with a cache that holds fewer
/// factorizations than the ladder has sizes: the second ladder finds its
/// short steps (all but the newest entry's slot are kept for them), where
/// least-recently-used eviction would miss every size again (each evicted
/// just before it is needed). The results equal an unbounded cache's.
#[test]
fn bounded_cache_keeps_the_short_steps_of_a_replayed_ladder() {
    let m = model(StrainMeasure::Cauchy);
    let cons = constraints(&m, false);
    let ladder: Vec<f64> = (0..8).flat_map(|k| [1e-3 * 2f64.powi(k); 2]).collect();
    let mut hs = ladder.clone();
    hs.extend(std::iter::repeat_n(0.128, 10));
    hs.extend(ladder.iter().copied());
    let sizes = 8;
    let mut one = ImplicitSolver::new();
    let mut st_one = rest(&m);
    run(&m, &cons, &mut one, &hs[..1], &mut st_one);
    let one_factor = one.cached_bytes();
    let slots = 4;
    let mut small = ImplicitSolver::new();
    small.cache_bytes = slots * one_factor + one_factor / 2;
    let mut big = ImplicitSolver::new();
    let (mut st_small, mut st_big) = (rest(&m), rest(&m));
    run(&m, &cons, &mut small, &hs, &mut st_small);
    run(&m, &cons, &mut big, &hs, &mut st_big);
    assert_eq!(st_small, st_big);
    assert_eq!(big.factorizations, sizes);
    // first ladder: every size once; second: at most the sizes that did
    // not fit beside the newest entry
    let at_most = sizes + (sizes - (slots - 1));
    println!(
        "ladder of {sizes} sizes twice, cache of {slots}: {} factorizations (LRU: {})",
        small.factorizations,
        2 * sizes
    );
    assert!(
        small.factorizations <= at_most,
        "{} factorizations, expected at most {at_most}",
        small.factorizations
    );
    assert!(small.cached_bytes() <= small.cache_bytes);
}

/// A contact set kept for many steps next to a masked base (k changed dofs
/// solved by Schur update on every step) is factorized as a base of its
/// own once the updates have cost about one factorization, exactly once,
/// not early, and the results stay those of the condensed path.
#[test]
fn kept_update_is_refactorized_once_it_has_cost_a_factorization() {
    let (m, bottom, top) = contact_slab();
    let press = Trajectory::ramp_hold(0.0, -1e-3, 0.0, 1.0);
    let free = contact_constraints(&bottom, &[], press.clone());
    let held = contact_constraints(&bottom, &top[..4], press); // 12 dofs from the base
    let n = m.n_dofs();
    let gravity = small_gravity(n);
    let mut reference = ImplicitSolver::new();
    let mut stable = ImplicitSolver::new();
    stable.stable_structure = true;
    let (mut st_r, mut st_s) = (rest(&m), rest(&m));
    let h = 2e-3;
    let mut promoted_at = None;
    let steps = 2000;
    for i in 0..steps {
        let cons = if i == 0 { &free } else { &held };
        let before = stable.factorizations;
        let (a, ra) = reference.step(&m, cons, &st_r, h, &gravity).unwrap();
        let (b, rb) = stable.step(&m, cons, &st_s, h, &gravity).unwrap();
        if i > 0 && stable.factorizations > before {
            assert!(promoted_at.is_none(), "refactorized again at step {i}");
            promoted_at = Some(i);
        }
        if i % 50 == 0 || Some(i) == promoted_at {
            let du = max_diff(&a.u, &b.u) / max_abs(&a.u).max(1e-300);
            let dl = max_diff(&ra.multipliers, &rb.multipliers) / max_abs(&ra.multipliers);
            assert!(du < 1e-9 && dl < 1e-9, "step {i}: u {du:e}, ℓ {dl:e}");
        }
        (st_r, st_s) = (a, b);
    }
    let at = promoted_at.expect("the kept update was never refactorized");
    println!("12-dof update refactorized as a base at step {at} of {steps}");
    // not early: a Schur update of 12 dofs is far cheaper per step than a
    // factorization, so it must serve many steps first
    assert!(at >= 100, "refactorized after {at} steps");
    assert_eq!(stable.factorizations, 2);
}
