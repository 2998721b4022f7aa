//! Newton's method on the convex complementary energy, with a backtracking line search.
//!
//! Unknowns `(H, V_top)`; residual `F = end_offset(H, V_top) − (Δr, Δz)` = ∇Ψ with
//! `Ψ = Φ − H·Δr − V_top·Δz`. A step is accepted when it lowers |F| or satisfies Armijo's
//! condition on Ψ; H is kept positive. Converged when the Newton step is below 1e-14 of the
//! force scale (quadratic convergence: the error is then far below that) or |F| reaches the
//! rounding floor.

use super::{CatenarySolution, Span, TetherError, TetherProperties, equations::Segment};

const MAX_ITERATIONS: usize = 100;
const MAX_HALVINGS: usize = 60;
const STEP_TOLERANCE: f64 = 1e-14;

struct Problem<'a> {
    span: &'a Span,
    props: &'a TetherProperties,
}

/// One evaluated state: the residual and its Jacobian.
struct State {
    h_n: f64,
    v_top_n: f64,
    residual_m: [f64; 2],
    jacobian: [[f64; 2]; 2],
}

impl State {
    fn residual_norm(&self) -> f64 {
        self.residual_m[0].hypot(self.residual_m[1])
    }
}

impl Problem<'_> {
    fn segment(&self, h_n: f64, v_top_n: f64) -> Segment {
        let weight_n = self.props.weight_n_per_m * self.span.length_m;
        Segment {
            h_n,
            v_start_n: v_top_n - weight_n,
            length_m: self.span.length_m,
            w_n_per_m: self.props.weight_n_per_m,
            ea_n: self.props.ea_n,
        }
    }

    fn evaluate(&self, h_n: f64, v_top_n: f64) -> State {
        let ((x, z), jacobian) = self.segment(h_n, v_top_n).end_offset_and_jacobian();
        State {
            h_n,
            v_top_n,
            residual_m: [x - self.span.dr_m, z - self.span.dz_m],
            jacobian,
        }
    }

    /// Ψ = Φ − H·Δr − V_top·Δz, the convex objective (only needed when |F| does not drop).
    fn objective(&self, h_n: f64, v_top_n: f64) -> f64 {
        self.segment(h_n, v_top_n).energy() - h_n * self.span.dr_m - v_top_n * self.span.dz_m
    }

    /// The Newton step `−J⁻¹F` (J is symmetric positive definite for H > 0).
    fn newton_step(&self, state: &State) -> Option<[f64; 2]> {
        let [[a, b], [_, d]] = state.jacobian;
        let det = a * d - b * b;
        let [fx, fz] = state.residual_m;
        let step = [-(d * fx - b * fz) / det, -(a * fz - b * fx) / det];
        (det > 0.0 && step[0].is_finite() && step[1].is_finite()).then_some(step)
    }

    /// Backtracks along `step` until the state improves; None when no improvement is possible.
    fn line_search(&self, state: &State, step: [f64; 2]) -> Option<State> {
        let slope = state.residual_m[0] * step[0] + state.residual_m[1] * step[1];
        let norm = state.residual_norm();
        let mut objective = None;
        let mut alpha = 1.0;
        for _ in 0..MAX_HALVINGS {
            let (h, v) = (state.h_n + alpha * step[0], state.v_top_n + alpha * step[1]);
            if h > 0.0 {
                let trial = self.evaluate(h, v);
                if trial.residual_norm() < norm {
                    return Some(trial);
                }
                let current =
                    *objective.get_or_insert_with(|| self.objective(state.h_n, state.v_top_n));
                if self.objective(h, v) <= current + 1e-4 * alpha * slope {
                    return Some(trial);
                }
            }
            alpha *= 0.5;
        }
        None
    }
}

/// Solves from the start `(H, V_top)`, H > 0.
pub(super) fn solve_from(
    span: &Span,
    props: &TetherProperties,
    start: (f64, f64),
) -> Result<CatenarySolution, TetherError> {
    let problem = Problem { span, props };
    let scale_m = span.length_m.max(span.dr_m.hypot(span.dz_m));
    let mut state = problem.evaluate(start.0, start.1);
    for iteration in 0..MAX_ITERATIONS {
        let Some(step) = problem.newton_step(&state) else {
            return Err(no_convergence(iteration, &state));
        };
        let force_scale_n = state.h_n + state.v_top_n.abs();
        let small = step[0].abs().max(step[1].abs()) <= STEP_TOLERANCE * force_scale_n;
        match problem.line_search(&state, step) {
            Some(next) => state = next,
            None if state.residual_norm() <= 1e-9 * scale_m => break,
            None => return Err(no_convergence(iteration, &state)),
        }
        if small || state.residual_norm() <= 1e-15 * scale_m {
            break;
        }
        if iteration + 1 == MAX_ITERATIONS {
            return Err(no_convergence(MAX_ITERATIONS, &state));
        }
    }
    Ok(super::from_forces(span, props, state.h_n, state.v_top_n))
}

fn no_convergence(iterations: usize, state: &State) -> TetherError {
    TetherError::NoConvergence {
        iterations,
        residual_m: state.residual_norm(),
    }
}
