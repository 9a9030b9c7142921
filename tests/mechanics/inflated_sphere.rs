//! Large inflation of a neo-Hookean thick sphere, through its pressure maximum, against an
//! independent one-dimensional radial solve of the same compressible law.
//!
//! # The reference
//! A sphere A ≤ R ≤ B deforms radially, R ↦ r(R), with stretches λ_r = dr/dR and
//! λ_θ = λ_φ = r/R, J = λ_r λ_θ². softreach's neo-Hookean law (`src/fem/material`, Bonet &
//! Wood) is `W = μ/2 (tr FᵀF − 3) − μ ln J + λ/2 (ln J)²`, here
//! `W(λ_r, λ_θ) = μ/2 (λ_r² + 2 λ_θ² − 3) − μ ln J + λ/2 (ln J)²`, with
//! `W_r = ∂W/∂λ_r = (μ (λ_r² − 1) + λ ln J) / λ_r` and, per hoop direction,
//! `W_θ = (μ (λ_θ² − 1) + λ ln J) / λ_θ`.
//! The pressure p in the cavity adds −p V = −p (4π/3) r(A)³ to the energy
//! `Π[r] = ∫_A^B 4π R² W(r', r/R) dR − p (4π/3) r(A)³`. Its first variation gives the
//! equilibrium `d/dR (R² W_r) = 2 R W_θ` and the boundary conditions `W_r(B) = 0` and
//! `W_r(A) = −p λ_θ(A)²`. With the Cauchy stresses `σ_r = W_r / λ_θ²` and
//! `σ_θ = W_θ / (λ_r λ_θ)` these are the radial equilibrium `dσ_r/dr + 2 (σ_r − σ_θ)/r = 0`
//! (from `d/dr (r² σ_r) = 2 r σ_θ`), `σ_r(b) = 0` and `σ_r(a) = −p`.
//!
//! Expanding `d/dR W_r = W_rr λ_r' + W_rθ λ_θ'` with `λ_θ' = (λ_r − λ_θ)/R`,
//! `W_rr = μ (1 + 1/λ_r²) + λ (1 − ln J)/λ_r²` and `W_rθ = 2λ / (λ_r λ_θ)` gives the
//! first-order system `r' = λ_r`, `λ_r' = [2 (W_θ − W_r)/R − W_rθ (λ_r − λ_θ)/R] / W_rr`.
//! For a given inner stretch λ_a = r(A)/A it is shot from R = A with r(A) = λ_a A and an
//! unknown λ_r(A) = s, integrated by the classical Runge–Kutta method in 400 steps to R = B,
//! and s is bisected until `W_r(B) = 0`; then `p = −W_r(s, λ_a)/λ_a²`. The test checks that
//! 800 steps change p by less than 1e-7 of it, and that at λ/μ → ∞ the reference gives the
//! incompressible law `p = μ [f(λ_b) − f(λ_a)]`, `f(λ) = 2/λ + 1/(2λ⁴)`,
//! `λ_b³ = 1 + (λ_a³ − 1)(A/B)³`, whose maximum for A/B = 0.8 is p/μ ≈ 0.275 at λ_a ≈ 1.49.
//!
//! # The finite-element model
//! The octant of the shell on symmetry supports (`tests/common/shells.rs`), quadratic, the
//! cavity its inner wall; A = 8 mm, B = 10 mm, E = 100 kPa, ν = 0.45. Under pressure control
//! the model cannot pass the maximum (there is no equilibrium beyond it), so the curve is
//! traced under volume control: the cavity's volume V is prescribed and the pressure is the
//! multiplier of that constraint, by Newton's method on the bordered system built from the
//! library's residual, tangent and actuator gradient (`shells::volume_controlled`). The inner
//! stretch is λ_a = (V/V₀)^{1/3}, V₀ the discrete cavity's volume at rest (for a sphere
//! V/V₀ = λ_a³ exactly, so the faceting of the inner wall cancels). The maximum is where
//! dp/dV, known at every solution from the same bordered system, changes sign, bisected.
//!
//! # Checks
//! The FE pressure at λ_a = 1.1, 1.2, …, 2.0 within 2 % of the reference, and the maximum
//! (its pressure and the stretch at it) within 2 %, on the octant meshes n × m = 4 × 1 (324
//! free DOFs) and 8 × 2 (2040), the finer one closer. Measured
//! (`cargo test --release --test mechanics inflated_sphere -- --nocapture`): the reference's
//! maximum is 9283.0 Pa (p/μ = 0.2692) at λ_a = 1.5142 (its incompressible limit: p/μ =
//! 0.27504 at λ_a = 1.4922); 4 × 1: pressures at most 0.13 % high, the maximum 0.052 % high
//! at a stretch 0.010 % low; 8 × 2: at most 0.011 %, the maximum 0.005 % high at a stretch
//! 0.001 % low. The bounds are the 2 %.

use crate::common::shells::{continue_to, octant_shell, pressure_maximum, rest_state, shell_model};
use softreach::fem::material::{Material, MaterialModel};

const A: f64 = 0.008;
const B: f64 = 0.010;
const E: f64 = 1.0e5;
const NU: f64 = 0.45;

/// Lamé parameters (μ, λ) of (E, ν).
fn lame(e: f64, nu: f64) -> (f64, f64) {
    (
        e / (2.0 * (1.0 + nu)),
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
    )
}

/// The radial solve of the compressible neo-Hookean sphere (see the module docs).
struct Radial {
    mu: f64,
    lambda: f64,
    a: f64,
    b: f64,
    steps: usize,
}

impl Radial {
    fn w_r(&self, lr: f64, lt: f64) -> f64 {
        let ln_j = (lr * lt * lt).ln();
        (self.mu * (lr * lr - 1.0) + self.lambda * ln_j) / lr
    }

    fn w_t(&self, lr: f64, lt: f64) -> f64 {
        let ln_j = (lr * lt * lt).ln();
        (self.mu * (lt * lt - 1.0) + self.lambda * ln_j) / lt
    }

    /// (r', λ_r') at radius `rr` (reference) with r and λ_r; None where J ≤ 0.
    fn rhs(&self, rr: f64, r: f64, lr: f64) -> Option<(f64, f64)> {
        let lt = r / rr;
        if !(lr > 0.0 && lt > 0.0) {
            return None;
        }
        let ln_j = (lr * lt * lt).ln();
        let w_rr = self.mu * (1.0 + 1.0 / (lr * lr)) + self.lambda * (1.0 - ln_j) / (lr * lr);
        let w_rt = 2.0 * self.lambda / (lr * lt);
        let num = 2.0 * (self.w_t(lr, lt) - self.w_r(lr, lt)) / rr - w_rt * (lr - lt) / rr;
        Some((lr, num / w_rr))
    }

    /// W_r at R = B after shooting from (λ_a, s); None where the path leaves J > 0 (too small
    /// an s: a compressive radial stress).
    fn shoot(&self, la: f64, s: f64) -> Option<f64> {
        let h = (self.b - self.a) / self.steps as f64;
        let (mut rr, mut r, mut lr) = (self.a, la * self.a, s);
        for _ in 0..self.steps {
            let k1 = self.rhs(rr, r, lr)?;
            let k2 = self.rhs(rr + 0.5 * h, r + 0.5 * h * k1.0, lr + 0.5 * h * k1.1)?;
            let k3 = self.rhs(rr + 0.5 * h, r + 0.5 * h * k2.0, lr + 0.5 * h * k2.1)?;
            let k4 = self.rhs(rr + h, r + h * k3.0, lr + h * k3.1)?;
            r += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            lr += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            rr += h;
        }
        (lr > 0.0 && r > 0.0).then(|| self.w_r(lr, r / rr))
    }

    /// The pressure (Pa) at inner stretch `la`.
    fn pressure(&self, la: f64) -> f64 {
        // W_r(B) grows with s; a failed path counts as negative (it failed by compression).
        let f = |s: f64| self.shoot(la, s).unwrap_or(f64::NEG_INFINITY);
        let (mut lo, mut hi) = (1e-3, la);
        while f(hi) <= 0.0 {
            hi *= 2.0;
        }
        while f(lo) > 0.0 {
            lo *= 0.5;
        }
        for _ in 0..100 {
            let m = 0.5 * (lo + hi);
            if f(m) > 0.0 {
                hi = m;
            } else {
                lo = m;
            }
        }
        let s = 0.5 * (lo + hi);
        -self.w_r(s, la) / (la * la)
    }

    /// The pressure maximum (λ_a, p) by golden-section search on [1.05, 2.5].
    fn maximum(&self) -> (f64, f64) {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut x0, mut x1) = (1.05, 2.5);
        let (mut c, mut d) = (x1 - g * (x1 - x0), x0 + g * (x1 - x0));
        let (mut pc, mut pd) = (self.pressure(c), self.pressure(d));
        while x1 - x0 > 1e-7 {
            if pc > pd {
                x1 = d;
                (d, pd) = (c, pc);
                c = x1 - g * (x1 - x0);
                pc = self.pressure(c);
            } else {
                x0 = c;
                (c, pc) = (d, pd);
                d = x0 + g * (x1 - x0);
                pd = self.pressure(d);
            }
        }
        let x = 0.5 * (x0 + x1);
        (x, self.pressure(x))
    }
}

fn reference(nu: f64, steps: usize) -> Radial {
    let (mu, lambda) = lame(E, nu);
    Radial {
        mu,
        lambda,
        a: A,
        b: B,
        steps,
    }
}

/// The incompressible neo-Hookean sphere, p/μ at inner stretch `la` (the formula).
fn incompressible(la: f64, ab: f64) -> f64 {
    let f = |l: f64| 2.0 / l + 1.0 / (2.0 * l.powi(4));
    let lb = (1.0 + (la.powi(3) - 1.0) * ab.powi(3)).cbrt();
    f(lb) - f(la)
}

#[test]
fn the_radial_reference_is_converged_and_has_the_incompressible_limit() {
    // Its own discretization: doubling the Runge-Kutta steps changes nothing that matters.
    let (coarse, fine) = (reference(NU, 400), reference(NU, 800));
    for la in [1.2, 1.5, 2.0] {
        let (p1, p2) = (coarse.pressure(la), fine.pressure(la));
        assert!((p1 - p2).abs() <= 1e-7 * p2, "λ_a = {la}: {p1} vs {p2}");
    }
    // ν → 1/2 (λ/μ = 1e5): the incompressible law.
    let nearly = reference(0.5 - 5e-6, 400);
    for la in [1.1, 1.3, 1.5, 1.8, 2.2] {
        let p = nearly.pressure(la) / nearly.mu;
        let want = incompressible(la, A / B);
        eprintln!("λ_a = {la}: p/μ {p:.6} (incompressible {want:.6})");
        assert!((p - want).abs() <= 1e-3 * want, "λ_a = {la}: {p} vs {want}");
    }
    let (la, p) = nearly.maximum();
    let p = p / nearly.mu;
    eprintln!("incompressible limit: maximum p/μ = {p:.5} at λ_a = {la:.4}");
    assert!((p - 0.275).abs() < 0.001, "p/μ at the maximum {p}");
    assert!((la - 1.49).abs() < 0.01, "λ_a at the maximum {la}");
}

/// The FE octant n × m against the reference: the largest relative error of p over the
/// stretches, and the errors of the maximum's pressure and stretch.
fn fe_against_reference(n: usize, m: usize) -> (f64, f64, f64) {
    let material = Material::try_new(MaterialModel::NeoHookean, E, NU, 0.0).unwrap();
    let model = shell_model(octant_shell(A, B, n, m), A, B, material, (0.0, 1e5));
    let radial = reference(NU, 400);
    let rest = rest_state(&model, 0);
    let v0 = rest.volume;
    let mut at = rest;
    let mut worst = 0.0f64;
    for i in 1..=10 {
        let la = 1.0 + 0.1 * i as f64;
        at = continue_to(&model, 0, &at, v0 * la.powi(3))
            .unwrap_or_else(|| panic!("{n} × {m}: no volume-controlled equilibrium at λ_a = {la}"));
        let want = radial.pressure(la);
        let e = (at.p - want).abs() / want;
        eprintln!(
            "{n} × {m}: λ_a = {la:.1}: p {:.2} Pa, reference {want:.2} Pa, {:+.3} %",
            at.p,
            100.0 * (at.p - want) / want
        );
        worst = worst.max(e);
    }
    let top = pressure_maximum(&model, 0, 0.1);
    let la = (top.volume / v0).cbrt();
    let (la_ref, p_ref) = radial.maximum();
    let (ep, el) = ((top.p - p_ref).abs() / p_ref, (la - la_ref).abs() / la_ref);
    eprintln!(
        "{n} × {m} ({} free dofs): maximum p {:.2} Pa at λ_a {la:.4}; reference {p_ref:.2} Pa at \
         {la_ref:.4}: {:+.3} %, {:+.3} %",
        model.n_free,
        top.p,
        100.0 * (top.p - p_ref) / p_ref,
        100.0 * (la - la_ref) / la_ref
    );
    (worst, ep, el)
}

#[test]
fn pressure_against_inner_stretch_through_the_maximum() {
    let mut worst = Vec::new();
    for (n, m) in [(4, 1), (8, 2)] {
        let (e, ep, el) = fe_against_reference(n, m);
        assert!(e < 0.02, "{n} × {m}: pressure {:.3} % off", 100.0 * e);
        assert!(
            ep < 0.02,
            "{n} × {m}: maximum pressure {:.3} % off",
            100.0 * ep
        );
        assert!(
            el < 0.02,
            "{n} × {m}: stretch at the maximum {:.3} % off",
            100.0 * el
        );
        worst.push(e.max(ep));
    }
    assert!(
        worst[1] < worst[0],
        "the finer mesh is not closer: {worst:?}"
    );
}
