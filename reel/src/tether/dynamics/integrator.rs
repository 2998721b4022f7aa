//! One linearly implicit Euler step of the lumped-mass chain, and the block-tridiagonal solve.
//!
//! Inner nodes `1..N` are the unknowns. With the state predicted to `x* = x + h·v`, `v* = v`
//! and the ends and `L` placed at the end of the step, the step solves
//! `(M − h·∂F/∂v − h²·∂F/∂x)·Δv = h·F(x*, v*)` and sets `v = v* + Δv`, `x = x* + h·Δv`.
//! Segment `j` contributes `K_j = ∂(T·q)/∂Δr` and `C_j = ∂(T·q)/∂Δv` to the diagonal blocks of
//! its two nodes and `−(h·C_j + h²·K_j)` to the off-diagonal block between them.

use nalgebra::{Matrix3, Vector3};

use super::LineProperties;

/// The prescribed end motion over one row interval: start values and constant rates.
pub(super) struct EndRamp {
    pub bottom_start_m: Vector3<f64>,
    pub bottom_mps: Vector3<f64>,
    pub top_start_m: Vector3<f64>,
    pub top_mps: Vector3<f64>,
    pub length_start_m: f64,
    pub length_mps: f64,
}

/// Scratch arrays, sized once for N segments.
#[derive(Debug, Clone)]
pub(super) struct Workspace {
    /// Per segment: the coupling block `h·C + h²·K`.
    coupling: Vec<Matrix3<f64>>,
    /// Per segment: the force `T·q` on its lower node.
    force: Vec<Vector3<f64>>,
    /// Per inner node: the eliminated diagonal block's inverse times the upper block.
    upper: Vec<Matrix3<f64>>,
    /// Per inner node: right-hand side, then the solution Δv.
    rhs: Vec<Vector3<f64>>,
    /// Per node: the BDF2 history terms x̂ and v̂ of the step.
    start_pos: Vec<Vector3<f64>>,
    start_vel: Vec<Vector3<f64>>,
    /// Per node: the state one step back.
    prev_pos: Vec<Vector3<f64>>,
    prev_vel: Vec<Vector3<f64>>,
    /// At rest since the start: the history is the current state for any step.
    rest: bool,
    /// The step of the history, s (BDF2 needs equal steps).
    history_step_s: Option<f64>,
}

impl Workspace {
    /// Forgets the multistep history (the ends' velocities jump at a row: BDF2 restarts).
    pub fn restart(&mut self) {
        self.history_step_s = None;
    }

    /// Scratch for the state `pos`, at rest.
    pub fn at_rest(pos: &[Vector3<f64>]) -> Self {
        let segments = pos.len() - 1;
        Self {
            start_pos: vec![Vector3::zeros(); segments + 1],
            prev_pos: pos.to_vec(),
            prev_vel: vec![Vector3::zeros(); segments + 1],
            rest: true,
            history_step_s: None,
            coupling: vec![Matrix3::zeros(); segments],
            force: vec![Vector3::zeros(); segments],
            upper: vec![Matrix3::zeros(); segments + 1],
            rhs: vec![Vector3::zeros(); segments + 1],
            start_vel: vec![Vector3::zeros(); segments + 1],
        }
    }
}

/// The scalar tension of one segment, N: `EA·max(ε, 0) + BA·ε̇`.
pub(super) fn segment_tension_n(
    p: &LineProperties,
    l: f64,
    ra: &Vector3<f64>,
    rb: &Vector3<f64>,
    va: &Vector3<f64>,
    vb: &Vector3<f64>,
) -> f64 {
    let d = rb - ra;
    let s = d.norm();
    let q = d / s;
    let elastic = if s > l { p.ea_n * (s / l - 1.0) } else { 0.0 };
    elastic + p.damping_ns * q.dot(&(vb - va)) / l
}

/// Segment `j`'s force on its lower node and the step's coupling block `h·C + h²·K`.
fn segment(
    p: &LineProperties,
    l: f64,
    h: f64,
    d: Vector3<f64>,
    dv: Vector3<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    let s = d.norm();
    let q = d / s;
    let taut = s > l;
    let rate = q.dot(&dv) / l;
    let tension = if taut { p.ea_n * (s / l - 1.0) } else { 0.0 } + p.damping_ns * rate;
    let qq = q * q.transpose();
    let transverse = Matrix3::identity() - qq;
    let axial_stiffness = if taut { p.ea_n / l } else { 0.0 };
    // ∂T/∂Δr through q in the damping term: BA/(l·s)·Δvᵀ(I − qqᵀ).
    let damping_turn = (transverse * dv).transpose() * (p.damping_ns / (l * s));
    let stiffness = qq * axial_stiffness + q * damping_turn + transverse * (tension / s);
    let damping = qq * (p.damping_ns / l);
    (q * tension, damping * h + stiffness * (h * h))
}

/// Weight, drag and added mass of inner node `i` (tangent from its neighbours), lumped on `l`.
fn node_loads(
    p: &LineProperties,
    l: f64,
    prev: &Vector3<f64>,
    next: &Vector3<f64>,
    vel: &Vector3<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    let chord = next - prev;
    let q = chord / chord.norm();
    let qq = q * q.transpose();
    let volume = p.area_m2() * l;
    let rho = p.air_density_kg_m3;
    let mass = Matrix3::identity() * (p.mass_kg_per_m * l)
        + (Matrix3::identity() - qq) * (rho * volume * p.ca_normal)
        + qq * (rho * volume * p.ca_axial);
    let u = Vector3::from(p.wind_mps) - vel;
    let u_axial = q * q.dot(&u);
    let u_normal = u - u_axial;
    let drag = u_normal * (0.5 * rho * p.cd_normal * p.diameter_m * l * u_normal.norm())
        + u_axial
            * (0.5 * rho * p.cd_axial * std::f64::consts::PI * p.diameter_m * l * u_axial.norm());
    let weight = Vector3::new(0.0, 0.0, -p.weight_n_per_m() * l);
    (weight + drag, mass)
}

/// Steps up to this length make one Newton iteration (linearly implicit BDF2): on the fixture a
/// second iteration moved the RMS difference to MoorDyn by < 0.001 % of the mean tension at 0.1
/// and 0.2 ms, while at 1 ms a single iteration goes unstable (bottom tension 14–21 N, MoorDyn
/// ≤ 1.6 N).
const LINEARLY_IMPLICIT_MAX_STEP_S: f64 = 5e-4;
/// Newton iterations per longer step at most; they stop earlier once the position update is
/// below [`POSITION_TOLERANCE_M`].
const MAX_ITERATIONS: usize = 8;
/// Convergence of a step's Newton iterations: largest node position update, m (a 0.3 m segment
/// of EA 1e5 N changes its tension by 3e-5 N over 1e-10 m).
const POSITION_TOLERANCE_M: f64 = 1e-10;

/// One step of `h` ending `tau` seconds into the row interval described by `ramp`: BDF2, or
/// implicit Euler on the first step after [`Workspace::restart`] (every row: the end velocities
/// jump there, and BDF2's history across the kink cost 7 % RMS of the top tension at 1 ms on the
/// fixture against 4.8 % restarted), solved by Newton's method. Returns the iterations made.
pub(super) fn step(
    p: &LineProperties,
    ramp: &EndRamp,
    tau: f64,
    h: f64,
    pos: &mut [Vector3<f64>],
    vel: &mut [Vector3<f64>],
    w: &mut Workspace,
) -> usize {
    let n = pos.len() - 1;
    // The BDF2 history x̂ = (4xₙ − xₙ₋₁)/3, v̂ likewise, β = 2h/3; at rest any h has history.
    let bdf2 = w.rest || w.history_step_s == Some(h);
    let beta = if bdf2 { 2.0 * h / 3.0 } else { h };
    for i in 1..n {
        let (x, v) = (pos[i], vel[i]);
        if bdf2 {
            w.start_pos[i] = (x * 4.0 - w.prev_pos[i]) / 3.0;
            w.start_vel[i] = (v * 4.0 - w.prev_vel[i]) / 3.0;
        } else {
            w.start_pos[i] = x;
            w.start_vel[i] = v;
        }
        w.prev_pos[i] = x;
        w.prev_vel[i] = v;
        // Predictor: the current velocity.
        pos[i] = w.start_pos[i] + v * beta;
    }
    w.rest = false;
    w.history_step_s = Some(h);
    pos[0] = ramp.bottom_start_m + ramp.bottom_mps * tau;
    vel[0] = ramp.bottom_mps;
    pos[n] = ramp.top_start_m + ramp.top_mps * tau;
    vel[n] = ramp.top_mps;
    let l = (ramp.length_start_m + ramp.length_mps * tau) / n as f64;
    let iterations = if h <= LINEARLY_IMPLICIT_MAX_STEP_S {
        1
    } else {
        MAX_ITERATIONS
    };
    for iteration in 1..=iterations {
        if newton(p, l, beta, pos, vel, w) <= POSITION_TOLERANCE_M {
            return iteration;
        }
    }
    iterations
}

/// One Newton iteration of `M·(v − v̂) = β·F(x̂ + β·v, v)`; returns the largest position update.
fn newton(
    p: &LineProperties,
    l: f64,
    beta: f64,
    pos: &mut [Vector3<f64>],
    vel: &mut [Vector3<f64>],
    w: &mut Workspace,
) -> f64 {
    let n = pos.len() - 1;
    for j in 0..n {
        let (force, coupling) = segment(p, l, beta, pos[j + 1] - pos[j], vel[j + 1] - vel[j]);
        w.force[j] = force;
        w.coupling[j] = coupling;
    }
    // Forward elimination over the inner nodes 1..n−1 (block Thomas).
    for i in 1..n {
        let (loads, mass) = node_loads(p, l, &pos[i - 1], &pos[i + 1], &vel[i]);
        let mut diag = mass + w.coupling[i - 1] + w.coupling[i];
        let mut rhs =
            (w.force[i] - w.force[i - 1] + loads) * beta - mass * (vel[i] - w.start_vel[i]);
        if i > 1 {
            // Row i's lower block is −coupling[i−1]; eliminate it with row i − 1.
            diag += w.coupling[i - 1] * w.upper[i - 1];
            rhs += w.coupling[i - 1] * w.rhs[i - 1];
        }
        let inv = diag
            .try_inverse()
            .unwrap_or_else(|| Matrix3::from_element(f64::NAN));
        // Row i's upper block is −coupling[i]: upper_i = diag⁻¹·(−coupling[i]).
        w.upper[i] = -(inv * w.coupling[i]);
        w.rhs[i] = inv * rhs;
    }
    // Back substitution: Δv_i = rhs_i − upper_i·Δv_{i+1}.
    let mut largest = 0.0_f64;
    for i in (1..n).rev() {
        if i + 1 < n {
            let next = w.rhs[i + 1];
            w.rhs[i] -= w.upper[i] * next;
        }
        vel[i] += w.rhs[i];
        let dx = w.rhs[i] * beta;
        pos[i] += dx;
        largest = largest.max(dx.amax());
    }
    if largest.is_finite() {
        largest
    } else {
        f64::INFINITY
    }
}
