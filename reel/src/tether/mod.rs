//! Elastic catenary statics of the tether between the reel exit and the UAV attachment.
//!
//! ## Frame, units and signs
//!
//! The reel tether exit is the bottom end, at the origin; the UAV attachment is the top end, at
//! `dr_m` horizontally (≥ 0) and `dz_m` up (z up; a negative `dz_m` is allowed and puts the UAV
//! below the exit). SI units, angles in radians. `length_m` is the **unstretched** length, the
//! weight per length `w` is per unstretched metre, `EA` is the axial stiffness (N).
//!
//! - `H` ([`CatenarySolution::horizontal_tension_n`]) is the same at both ends, ≥ 0.
//! - `V_top` ([`CatenarySolution::v_top_n`]) is the vertical component at the UAV, positive when
//!   the tether pulls the UAV down; `V_bottom` ([`CatenarySolution::v_bottom_n`]) the vertical
//!   component at the reel exit, positive when the tether pulls the exit up. Force balance:
//!   `V_top − V_bottom = w·L`.
//! - The arrival angle β = atan2(V_top, H) is the tether's angle above the horizontal at the UAV;
//!   the departure angle γ = atan2(V_bottom, H) at the reel exit (negative: the tether leaves
//!   the reel downward, the span hangs below the exit first).
//!
//! ## Model
//!
//! MoorPy's fully suspended elastic catenary (no seabed), with `W = w·L` and `V_bottom = V_top − W`:
//!
//! ```text
//! Δr = H/w·[asinh(V_top/H) − asinh(V_bottom/H)] + H·L/EA
//! Δz = H/w·[√(1+(V_top/H)²) − √(1+(V_bottom/H)²)] + (V_top + V_bottom)·L/(2·EA)
//! ```
//!
//! One pair of equations for slack and taut (stretched) spans. They are the gradient of the
//! convex complementary energy `Φ(H, V_top) = ∫T ds + ∫T²/(2EA) ds`, so [`solve`] minimises
//! `Φ − H·Δr − V_top·Δz` by Newton's method with a backtracking line search: it converges from
//! any start, and for finite `EA` a solution always exists. A vertical span (`dr_m = 0`) is
//! solved in closed form (a straight taut tether, or one folded on itself with zero tension at
//! the fold). See `docs/tether.md`.

mod equations;
mod inextensible;

use equations::Segment;
pub use inextensible::inextensible_parameter_m;

/// Mechanical properties of the tether.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherProperties {
    /// Weight per unstretched length w, N/m (> 0).
    pub weight_n_per_m: f64,
    /// Axial stiffness EA, N (> 0).
    pub ea_n: f64,
}

impl TetherProperties {
    /// Validated properties: both finite and positive.
    pub fn new(weight_n_per_m: f64, ea_n: f64) -> Result<Self, TetherError> {
        let props = Self {
            weight_n_per_m,
            ea_n,
        };
        props.validate()?;
        Ok(props)
    }

    /// Checks that both properties are finite and positive.
    pub fn validate(&self) -> Result<(), TetherError> {
        check_positive("weight_n_per_m", self.weight_n_per_m)?;
        check_positive("ea_n", self.ea_n)
    }
}

/// The geometry of one span: where the UAV attachment is relative to the reel exit, and how
/// much tether is out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// Horizontal distance reel exit → UAV attachment, m (≥ 0).
    pub dr_m: f64,
    /// Height of the UAV attachment above the reel exit, m.
    pub dz_m: f64,
    /// Unstretched tether length, m (> 0).
    pub length_m: f64,
}

impl Span {
    /// Checks that the span is finite, `dr_m ≥ 0` and `length_m > 0`.
    pub fn validate(&self) -> Result<(), TetherError> {
        check_finite("dr_m", self.dr_m)?;
        check_finite("dz_m", self.dz_m)?;
        check_positive("length_m", self.length_m)?;
        if self.dr_m < 0.0 {
            return Err(TetherError::NegativeHorizontalDistance { dr_m: self.dr_m });
        }
        Ok(())
    }
}

/// The static equilibrium of one span (see the module docs for signs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CatenarySolution {
    /// Horizontal tension H, N (same at both ends), ≥ 0.
    pub horizontal_tension_n: f64,
    /// Vertical tension at the UAV, N; positive = pulls the UAV down.
    pub v_top_n: f64,
    /// Vertical tension at the reel exit, N; positive = pulls the exit up.
    pub v_bottom_n: f64,
    /// Tension at the UAV, N.
    pub tension_top_n: f64,
    /// Tension at the reel exit, N.
    pub tension_bottom_n: f64,
    /// Arrival angle β at the UAV above the horizontal, rad.
    pub arrival_angle_rad: f64,
    /// Departure angle γ at the reel exit above the horizontal, rad (negative: leaves downward).
    pub departure_angle_rad: f64,
    /// Stretched length, m.
    pub stretched_length_m: f64,
}

/// Why a span has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TetherError {
    /// An input is NaN or infinite.
    #[error("{name} is not finite ({value})")]
    NonFinite {
        /// The input's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An input that must be positive is not.
    #[error("{name} must be > 0, got {value}")]
    NotPositive {
        /// The input's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The horizontal distance is negative.
    #[error("dr_m must be >= 0, got {dr_m}")]
    NegativeHorizontalDistance {
        /// The horizontal distance, m.
        dr_m: f64,
    },
    /// The inextensible catenary (eq. 3) needs a tether longer than the chord.
    #[error("an inextensible tether of {length_m} m cannot hang over a {chord_m} m chord")]
    TooShortForCatenary {
        /// Unstretched length, m.
        length_m: f64,
        /// Straight-line distance between the ends, m.
        chord_m: f64,
    },
    /// Eq. 3 is degenerate for a vertical span (dr = 0).
    #[error("eq. 3 has no catenary parameter for a vertical span (dr_m = 0)")]
    VerticalSpan,
    /// Newton's method did not converge (should not happen for valid input: a finding).
    #[error(
        "the catenary solver did not converge ({iterations} iterations, residual {residual_m} m)"
    )]
    NoConvergence {
        /// Iterations made.
        iterations: usize,
        /// Remaining end-point error, m.
        residual_m: f64,
    },
}

pub(crate) fn check_finite(name: &'static str, value: f64) -> Result<(), TetherError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(TetherError::NonFinite { name, value })
    }
}

pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), TetherError> {
    check_finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(TetherError::NotPositive { name, value })
    }
}

/// Solves the span from a cold start (the inextensible catenary, or a straight taut tether).
pub fn solve(span: &Span, props: &TetherProperties) -> Result<CatenarySolution, TetherError> {
    span.validate()?;
    props.validate()?;
    if span.dr_m == 0.0 {
        return Ok(solve_vertical(span, props));
    }
    let start = cold_start(span, props);
    newton::solve_from(span, props, start)
}

/// Solves the span starting from a nearby solution (the previous tick's): the plant's fast path.
/// Falls back to a cold start when the guess is unusable.
pub fn solve_near(
    span: &Span,
    props: &TetherProperties,
    guess: &CatenarySolution,
) -> Result<CatenarySolution, TetherError> {
    span.validate()?;
    props.validate()?;
    if span.dr_m == 0.0 {
        return Ok(solve_vertical(span, props));
    }
    let (h, v) = (guess.horizontal_tension_n, guess.v_top_n);
    if h.is_finite()
        && v.is_finite()
        && h > 0.0
        && let Ok(solution) = newton::solve_from(span, props, (h, v))
    {
        return Ok(solution);
    }
    solve(span, props)
}

/// Starting forces `(H, V_top)`: the inextensible catenary when the tether is longer than the
/// chord, otherwise a straight tether stretched to the chord.
fn cold_start(span: &Span, props: &TetherProperties) -> (f64, f64) {
    let w = props.weight_n_per_m;
    if let Some(start) = inextensible::slack_start(span.dr_m, span.dz_m, span.length_m, w) {
        return start;
    }
    let chord_m = span.dr_m.hypot(span.dz_m);
    let weight_n = w * span.length_m;
    let stretch_n = props.ea_n * (chord_m - span.length_m) / span.length_m;
    let tension_n = stretch_n.max(0.0) + weight_n;
    (
        tension_n * span.dr_m / chord_m,
        tension_n * span.dz_m / chord_m + 0.5 * weight_n,
    )
}

/// The vertical span in closed form: straight and taut when the tether is short enough, else
/// folded on itself with zero tension at the fold (the limit of the catenary as dr → 0).
fn solve_vertical(span: &Span, props: &TetherProperties) -> CatenarySolution {
    let (w, ea, l, dz) = (props.weight_n_per_m, props.ea_n, span.length_m, span.dz_m);
    let weight_n = w * l;
    let reach_m = l * (1.0 + weight_n / (2.0 * ea));
    let v_top_n = if dz.abs() >= reach_m {
        ea * (dz - dz.signum() * l) / l + 0.5 * weight_n
    } else {
        // Unstretched length between the fold and the UAV, s₁ − s₂ = Δz / (1 + W/2EA).
        let upper_m = 0.5 * (l + dz / (1.0 + weight_n / (2.0 * ea)));
        w * upper_m
    };
    from_forces(span, props, 0.0, v_top_n)
}

/// The full solution from the end forces.
fn from_forces(span: &Span, props: &TetherProperties, h_n: f64, v_top_n: f64) -> CatenarySolution {
    let v_bottom_n = v_top_n - props.weight_n_per_m * span.length_m;
    let segment = Segment {
        h_n,
        v_start_n: v_bottom_n,
        length_m: span.length_m,
        w_n_per_m: props.weight_n_per_m,
        ea_n: props.ea_n,
    };
    CatenarySolution {
        horizontal_tension_n: h_n,
        v_top_n,
        v_bottom_n,
        tension_top_n: h_n.hypot(v_top_n),
        tension_bottom_n: h_n.hypot(v_bottom_n),
        arrival_angle_rad: v_top_n.atan2(h_n),
        departure_angle_rad: v_bottom_n.atan2(h_n),
        stretched_length_m: segment.stretched_length_m(),
    }
}

impl CatenarySolution {
    /// `n` points `[r, z]` (m) along the tether from the reel exit to the UAV, equally spaced in
    /// unstretched arc length (both ends included when `n ≥ 2`; `n = 1` gives the reel exit).
    pub fn shape(&self, span: &Span, props: &TetherProperties, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let fraction = if n > 1 {
                    i as f64 / (n - 1) as f64
                } else {
                    0.0
                };
                let (r, z) = Segment {
                    h_n: self.horizontal_tension_n,
                    v_start_n: self.v_bottom_n,
                    length_m: span.length_m * fraction,
                    w_n_per_m: props.weight_n_per_m,
                    ea_n: props.ea_n,
                }
                .end_offset_m();
                [r, z]
            })
            .collect()
    }
}

mod newton;

pub mod dynamics;

#[cfg(test)]
mod tests;
