//! The exact static equilibrium of the lumped-mass chain (the dynamics' initial state).
//!
//! At rest there is no damping or drag; every inner node carries the weight `w·l` of one
//! segment. The horizontal tension `H` is the same in every segment and the vertical component
//! of segment `j` is `V_j = V₀ + j·w·l` (`V₀` at the bottom segment, positive = rising towards
//! the top). Segment `j` then spans `l·(1 + T_j/EA)·(H, V_j)/T_j` (horizontal along the span,
//! vertical), `T_j = √(H² + V_j²)`, and `(H, V₀)` solve the 2×2 closure
//! `Σ_j span_j = (Δr, Δz)` by Newton's method from the continuous elastic catenary of
//! [`crate::tether::solve`] (the two differ by O(1/N²)). The Jacobian is symmetric positive
//! definite (the closure is the gradient of a convex complementary energy), so Newton with a
//! backtracking line search converges; a span with no horizontal extent is refused.

use super::{DynamicsError, EndPoints};
use crate::tether::{self, Span, TetherProperties};

/// The discrete equilibrium: node positions and the tension components.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteEquilibrium {
    /// Node positions from the bottom end (node 0) to the top end (node N), m.
    pub nodes_m: Vec<[f64; 3]>,
    /// Horizontal tension H, N (> 0).
    pub horizontal_tension_n: f64,
    /// Vertical tension component of the bottom segment V₀, N (positive = rising to the top).
    pub v_bottom_segment_n: f64,
    /// The segments' tensions `T_j`, N, bottom first.
    pub segment_tensions_n: Vec<f64>,
    /// Largest closure error of the solve, m.
    pub closure_m: f64,
}

/// The chain being closed: segment count, unstretched segment length, its weight, EA, span.
struct Chain {
    n: usize,
    l: f64,
    wl: f64,
    ea: f64,
    dr: f64,
    dz: f64,
}

/// Closure residual `(Σ sx − Δr, Σ sz − Δz)` and its Jacobian by (H, V₀): `[rx, rz, jhh, jhv, jvv]`.
fn closure(c: &Chain, h: f64, v0: f64) -> [f64; 5] {
    let Chain {
        n,
        l,
        wl,
        ea,
        dr,
        dz,
    } = *c;
    let (mut sx, mut sz, mut jhh, mut jhv, mut jvv) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for j in 0..n {
        let v = v0 + j as f64 * wl;
        let t = h.hypot(v);
        let f = l * (1.0 + t / ea) / t;
        sx += h * f;
        sz += v * f;
        let k = l / (t * t * t);
        jhh += k * v * v + l / ea;
        jhv -= k * h * v;
        jvv += k * h * h + l / ea;
    }
    [sx - dr, sz - dz, jhh, jhv, jvv]
}

/// Solves the discrete equilibrium of `segments` segments of weight `w_n_per_m` per unstretched
/// metre (in air) and stiffness `ea_n` between `ends`.
pub fn discrete_equilibrium(
    ends: &EndPoints,
    segments: usize,
    ea_n: f64,
    w_n_per_m: f64,
) -> Result<DiscreteEquilibrium, DynamicsError> {
    let fail = |reason: String| DynamicsError::NoEquilibrium { segments, reason };
    let d = [
        ends.top_m[0] - ends.bottom_m[0],
        ends.top_m[1] - ends.bottom_m[1],
        ends.top_m[2] - ends.bottom_m[2],
    ];
    let dr = d[0].hypot(d[1]);
    let dz = d[2];
    if dr <= 1e-9 * ends.length_m {
        return Err(fail("the ends are vertically above each other".into()));
    }
    if w_n_per_m.is_nan() || w_n_per_m <= 0.0 {
        return Err(fail(format!(
            "weight in air {w_n_per_m} N/m is not positive"
        )));
    }
    let n = segments;
    let l = ends.length_m / n as f64;
    let wl = w_n_per_m * l;
    let props = TetherProperties::new(w_n_per_m, ea_n).map_err(|e| fail(e.to_string()))?;
    let span = Span {
        dr_m: dr,
        dz_m: dz,
        length_m: ends.length_m,
    };
    let cat = tether::solve(&span, &props).map_err(|e| fail(e.to_string()))?;
    let (mut h, mut v0) = (cat.horizontal_tension_n, cat.v_bottom_n + 0.5 * wl);
    let scale = dr.hypot(dz).max(ends.length_m);
    let chain = Chain {
        n,
        l,
        wl,
        ea: ea_n,
        dr,
        dz,
    };
    let norm = |r: &[f64; 5]| r[0].hypot(r[1]);
    let mut r = closure(&chain, h, v0);
    for _ in 0..100 {
        if norm(&r) <= 1e-14 * scale {
            break;
        }
        let det = r[2] * r[4] - r[3] * r[3];
        let dh = -(r[4] * r[0] - r[3] * r[1]) / det;
        let dv = -(-r[3] * r[0] + r[2] * r[1]) / det;
        let mut alpha = 1.0;
        loop {
            let (h1, v1) = (h + alpha * dh, v0 + alpha * dv);
            if h1 > 0.0 {
                let r1 = closure(&chain, h1, v1);
                if norm(&r1) < norm(&r) || alpha < 1e-6 {
                    (h, v0, r) = (h1, v1, r1);
                    break;
                }
            }
            alpha *= 0.5;
            if alpha < 1e-12 {
                return Err(fail("Newton's line search failed".into()));
            }
        }
    }
    let closure_m = r[0].abs().max(r[1].abs());
    if closure_m.is_nan() || closure_m > 1e-9 * scale {
        return Err(fail(format!("closure error {closure_m} m")));
    }
    Ok(build(ends, &chain, h, v0, closure_m))
}

fn build(ends: &EndPoints, c: &Chain, h: f64, v0: f64, closure_m: f64) -> DiscreteEquilibrium {
    let Chain {
        n, l, wl, ea, dr, ..
    } = *c;
    let e = [
        (ends.top_m[0] - ends.bottom_m[0]) / dr,
        (ends.top_m[1] - ends.bottom_m[1]) / dr,
    ];
    let mut nodes = Vec::with_capacity(n + 1);
    let mut tensions = Vec::with_capacity(n);
    let (mut x, mut z) = (0.0, 0.0);
    nodes.push(ends.bottom_m);
    for j in 0..n {
        let v = v0 + j as f64 * wl;
        let t = h.hypot(v);
        let f = l * (1.0 + t / ea) / t;
        x += h * f;
        z += v * f;
        tensions.push(t);
        nodes.push([
            ends.bottom_m[0] + e[0] * x,
            ends.bottom_m[1] + e[1] * x,
            ends.bottom_m[2] + z,
        ]);
    }
    nodes[n] = ends.top_m;
    DiscreteEquilibrium {
        nodes_m: nodes,
        horizontal_tension_n: h,
        v_bottom_segment_n: v0,
        segment_tensions_n: tensions,
        closure_m,
    }
}
