//! The local corrector (`statics::corrector`), the engine's half that every continuation
//! uses: from a predictor near an equilibrium it reaches the equilibrium the globalized static
//! solver finds from rest, chord steps reuse a factor without factorizing, and it gives up
//! rather than wander where it has no factor or its predictor is too far; an indefinite
//! tangent is shifted, the next search starting near the last shift.

use crate::common::ARC;
use softreach::scenario::Scenario;
use softreach::statics::corrector::{ChordRule, Corrector, Progress};
use softreach::statics::{Model, NewtonSettings, Start, StaticSolver};

fn model() -> Model {
    Scenario::parse(ARC, None).unwrap().build_model().unwrap().0
}

fn from_rest(model: &Model, u: f64) -> Vec<f64> {
    let mut s = StaticSolver::new(model, NewtonSettings::default()).unwrap();
    let eq = s.solve(model, &[u], Start::Rest).unwrap();
    assert!(eq.converged);
    eq.q
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn newton_from_a_neighbour_reaches_the_static_solvers_equilibrium() {
    // (The arc beam is strongly nonlinear: from the equilibrium at 3 N, plain Newton to 3.3 N
    // overshoots to a residual three times the start's before it converges, which the
    // corrector's halving rule rightly gives up on; 1 % is a neighbour.)
    let m = model();
    let rtol = NewtonSettings::default().rtol;
    let q3 = from_rest(&m, 3.0);
    let q303 = from_rest(&m, 3.03);
    let mut c = Corrector::new(&m).unwrap();
    assert!(!c.has_factor());
    // No factor yet: chord steps cannot start, and the predictor is left as it is.
    let mut q = q3.clone();
    let p = c
        .chord(&m, &mut q, &[3.03], 1.0, None, ChordRule::at(rtol))
        .unwrap();
    assert_eq!(p, Progress::Worse);
    assert_eq!(q, q3);
    assert_eq!(c.counters.chord_steps, 0);
    // Newton from the neighbour's equilibrium.
    let solved = c
        .newton(&m, &mut q, &[3.03], rtol, 6, ChordRule::below(rtol))
        .unwrap()
        .expect("a neighbour 0.03 N away is close enough for Newton");
    assert!(solved.residual <= rtol, "{solved:?}");
    assert!(c.has_factor());
    assert!(c.counters.newton_steps >= 1);
    assert_eq!(c.factorizations(), c.counters.factorizations);
    // The same equilibrium as the static solver's from rest, to the tolerance's digits.
    let size = m.size();
    assert!(
        max_diff(&q, &q303) <= 1e-7 * size,
        "{}",
        max_diff(&q, &q303)
    );
    // Where it converged right after an assembly, the tangent is the one at the solution.
    if solved.tangent {
        let mut k = vec![0.0; m.pattern.nnz()];
        let mut r = vec![0.0; m.n_free];
        let mut scratch = Default::default();
        m.assemble_into(&q, &[3.03], 1.0, &mut r, Some(&mut k), &mut scratch)
            .unwrap();
        assert!(max_diff(&k, c.tangent()) == 0.0);
    }
}

#[test]
fn chord_steps_reuse_the_factor_of_a_nearby_state() {
    let m = model();
    let rtol = NewtonSettings::default().rtol;
    let q2 = from_rest(&m, 2.0);
    let q201 = from_rest(&m, 2.01);
    let mut c = Corrector::new(&m).unwrap();
    // A factor at the equilibrium at 2 N.
    let mut q = q2.clone();
    assert!(c.residual(&m, &q, &[2.0], 1.0, true).unwrap().unwrap() <= rtol);
    assert!(c.factorize(&m, &q, &[2.0], 1.0).unwrap());
    let f0 = c.counters.factorizations;
    // Chord steps to the equilibrium at 2.01 N with it: no factorization.
    let p = c
        .chord(&m, &mut q, &[2.01], 1.0, None, ChordRule::at(rtol))
        .unwrap();
    let Progress::Converged(r) = p else {
        panic!("chord steps from a 0.01 N neighbour should converge: {p:?}");
    };
    assert!(r <= rtol);
    assert_eq!(c.counters.factorizations, f0);
    assert!(c.counters.chord_steps >= 1);
    assert!(max_diff(&q, &q201) <= 1e-7 * m.size());
    // Already converged: no step at all.
    let steps = c.counters.chord_steps;
    let p = c
        .chord(&m, &mut q, &[2.01], 1.0, None, ChordRule::at(rtol))
        .unwrap();
    assert!(matches!(p, Progress::Converged(_)));
    assert_eq!(c.counters.chord_steps, steps);
}

#[test]
fn newton_gives_up_on_a_predictor_it_cannot_reach_quickly() {
    let m = model();
    let rtol = NewtonSettings::default().rtol;
    let mut c = Corrector::new(&m).unwrap();
    // From rest to the full tension in at most one Newton step: not enough, and it says so.
    let mut q = vec![0.0; m.n_free];
    let solved = c
        .newton(&m, &mut q, &[6.0], rtol, 1, ChordRule::at(rtol))
        .unwrap();
    assert!(solved.is_none(), "{solved:?}");
    // The static solver, globalized, finds it from rest.
    let q6 = from_rest(&m, 6.0);
    assert!(q6.iter().any(|v| v.abs() > 1e-3));
}

#[test]
fn an_indefinite_tangent_is_shifted_and_the_next_search_starts_near_the_last_shift() {
    // The tangent at rest with its first diagonal entry negated is indefinite. The search
    // tries the exact tangent, then shifts τ · max(|K_ii|, 1e-6 max |K_jj|) from MIN_SHIFT up
    // by decades; a shift that makes K_00 + τ |K_00| positive needs τ > 2 at least, so the
    // first search takes at least 1 + 9 factorizations. The second search of a like tangent
    // starts a decade below the shift that worked: at most three.
    use softreach::statics::corrector::{MAX_SHIFT, MIN_SHIFT};
    let m = model();
    let mut c = Corrector::new(&m).unwrap();
    let q = vec![0.0; m.n_free];
    c.residual(&m, &q, &[1.0], 1.0, true).unwrap().unwrap();
    let diag = &m.pattern.diag;
    let k00 = c.tangent()[diag[0]];
    assert!(k00 > 0.0);
    c.tangent_mut()[diag[0]] = -k00;
    assert!(
        !c.factorize_tangent(),
        "the negated entry makes it indefinite"
    );
    let f0 = c.counters.factorizations;
    assert!(c.factorize_shifted(diag, false));
    let first = c.counters.factorizations - f0;
    assert!(first >= 10, "{first}");
    // τ from MIN_SHIFT by decades to the one that worked, each a factorization.
    let tau = MIN_SHIFT * 10f64.powi(first as i32 - 2);
    assert!(tau > 2.0 && tau <= MAX_SHIFT * 1.0001, "{tau}");
    let f1 = c.counters.factorizations;
    assert!(c.factorize_shifted(diag, false));
    let second = c.counters.factorizations - f1;
    assert!((2..=3).contains(&second), "{second}");
    assert_eq!(c.factorizations(), c.counters.factorizations);
    assert!(c.has_factor());
}
