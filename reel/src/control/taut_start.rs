//! Where a taut run starts: its own static equilibrium, so the reel-in torque does not snap a
//! slack tether taut at start-up.
//!
//! ## Physics, units and signs
//!
//! With the spool at rest the reel's equation of motion (`rig::plant::reel`,
//! `J·ω̇ = τ_motor + r·T_bottom − τ_friction`) balances without any friction when the tether's
//! torque at the drum cancels the motor's: `r·T_bottom = −τ_motor`. So the taut baseline's
//! static tension at the reel exit is `T_static = −torque_nm / drum_radius_m` (N, ≥ 0; a
//! reel-in torque is negative). Any tension within `±τ_breakaway / r` of it is also static
//! (stiction); `T_static` is the middle of that band, so the start does not lean on friction.
//!
//! The start length is the unstretched length `L` whose elastic catenary (`crate::tether`, the
//! same model the plant uses) has exactly `T_bottom = T_static` for the span `(Δr, Δz)` (UAV
//! attachment − reel exit, z up, Δr ≥ 0, m). For the taut baseline's tensions (tens of N on a
//! few metres of 0.40 N/m tether) `L` is the straight-line distance less the elastic stretch,
//! `L ≈ (chord + sag arc) / (1 + T/EA)`, the sag adding a little (`w⊥²·chord³ / 24T²`, w⊥ the
//! weight across the chord: 0.2 mm at 25 N on the default rig, against 1.1 mm of stretch). `T_bottom(L)` falls as `L` grows on the
//! taut branch; a long tether hangs in a deep loop and its end tensions grow again, so there is a
//! least reel-exit tension a span can hang with: a torque weaker than that has no taut
//! equilibrium ([`TautStartError::TooWeak`]).
//!
//! Solved by bisection on `L` between a length that is certainly too short (the tether would
//! have to stretch by more than twice `(T_static + w·chord)/EA`) and the first length past the
//! chord whose tension is below `T_static`; the root is then bracketed on the taut branch.

use crate::tether::{self, CatenarySolution, Span, TetherError, TetherProperties};

use super::{ControlError, TautParams, require_positive};

/// The geometry a taut run starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TautStart {
    /// Horizontal distance reel exit → UAV attachment (m, ≥ 0).
    pub dr_m: f64,
    /// Height of the UAV attachment above the reel exit (m).
    pub dz_m: f64,
    /// Spool drum radius (m, > 0): turns the torque into a line pull.
    pub drum_radius_m: f64,
    /// The tether's weight per length and axial stiffness.
    pub tether: TetherProperties,
}

/// The taut start: the length and the catenary it hangs in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TautEquilibrium {
    /// Unstretched tether length to start with (m).
    pub length_m: f64,
    /// The reel-in torque's static tension at the reel exit (N), `−torque_nm / drum_radius_m`.
    pub static_tension_n: f64,
    /// Straight-line distance reel exit → UAV attachment (m).
    pub chord_m: f64,
    /// The elastic catenary of the span at `length_m` (its `tension_bottom_n` is
    /// `static_tension_n` to the solver's precision).
    pub solution: CatenarySolution,
}

/// Why a taut run has no start length.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TautStartError {
    /// A taut or drum parameter is invalid.
    #[error("{0}")]
    Parameter(#[from] ControlError),
    /// The span or tether is invalid, or the catenary solver failed.
    #[error("tether: {0}")]
    Tether(#[from] TetherError),
    /// The torque is too weak to hold this span taut.
    #[error(
        "the reel-in torque holds {static_tension_n} N at the reel exit, below the least \
         tension ({least_tension_n} N) this span can hang with: no taut equilibrium"
    )]
    TooWeak {
        /// The torque's static tension at the reel exit (N).
        static_tension_n: f64,
        /// The least reel-exit tension found for the span (N).
        least_tension_n: f64,
    },
}

impl TautParams {
    /// The tension at the reel exit that the torque holds with the spool at rest and no
    /// friction: `−torque_nm / drum_radius_m` (N).
    pub fn static_tension_n(&self, drum_radius_m: f64) -> f64 {
        -self.torque_nm / drum_radius_m
    }
}

/// Bisection steps at most (each halves the bracket; 200 is far more than f64 needs).
const MAX_BISECTIONS: usize = 200;
/// Growth of the upper bracket per step past the chord.
const GROWTH: f64 = 1.02;
/// The upper bracket is searched up to this many chords.
const MAX_CHORDS: f64 = 4.0;

/// The length at which the span's reel-exit tension equals the torque's static tension.
pub fn taut_equilibrium(
    start: &TautStart,
    params: &TautParams,
) -> Result<TautEquilibrium, TautStartError> {
    params.validate()?;
    require_positive("drum_radius_m", start.drum_radius_m)?;
    start.tether.validate()?;
    let target_n = params.static_tension_n(start.drum_radius_m);
    let chord_m = start.dr_m.hypot(start.dz_m);
    let span = |length_m| Span {
        dr_m: start.dr_m,
        dz_m: start.dz_m,
        length_m,
    };
    span(1.0).validate()?;
    require_positive("the span's chord (m)", chord_m)?;
    let bottom = |length_m: f64| -> Result<CatenarySolution, TautStartError> {
        Ok(tether::solve(&span(length_m), &start.tether)?)
    };
    if target_n <= 0.0 {
        return Err(TautStartError::TooWeak {
            static_tension_n: target_n,
            least_tension_n: least_tension_n(&bottom, chord_m)?,
        });
    }
    let w = start.tether.weight_n_per_m;
    // Too short: T_bottom ≥ 2·T_static + w·chord there (module docs).
    let mut short_m = chord_m / (1.0 + 2.0 * (target_n + w * chord_m) / start.tether.ea_n);
    let mut long_m = upper_bracket_m(&bottom, chord_m, target_n)?;
    for _ in 0..MAX_BISECTIONS {
        let mid_m = 0.5 * (short_m + long_m);
        if mid_m <= short_m || mid_m >= long_m {
            break;
        }
        if bottom(mid_m)?.tension_bottom_n > target_n {
            short_m = mid_m;
        } else {
            long_m = mid_m;
        }
    }
    let (lo, hi) = (bottom(short_m)?, bottom(long_m)?);
    let (length_m, solution) =
        if (lo.tension_bottom_n - target_n).abs() <= (hi.tension_bottom_n - target_n).abs() {
            (short_m, lo)
        } else {
            (long_m, hi)
        };
    Ok(TautEquilibrium {
        length_m,
        static_tension_n: target_n,
        chord_m,
        solution,
    })
}

/// The first length from the chord on (growing by [`GROWTH`]) whose reel-exit tension is at or
/// below `target_n`; `TooWeak` when the tension stops falling first.
fn upper_bracket_m(
    bottom: &impl Fn(f64) -> Result<CatenarySolution, TautStartError>,
    chord_m: f64,
    target_n: f64,
) -> Result<f64, TautStartError> {
    let mut length_m = chord_m;
    let mut tension_n = bottom(length_m)?.tension_bottom_n;
    while tension_n > target_n {
        let next_m = length_m * GROWTH;
        let next_n = bottom(next_m)?.tension_bottom_n;
        if next_n >= tension_n || next_m > MAX_CHORDS * chord_m {
            return Err(TautStartError::TooWeak {
                static_tension_n: target_n,
                least_tension_n: tension_n.min(next_n),
            });
        }
        length_m = next_m;
        tension_n = next_n;
    }
    Ok(length_m)
}

/// The least reel-exit tension on the grid from the chord to [`MAX_CHORDS`] chords (N).
fn least_tension_n(
    bottom: &impl Fn(f64) -> Result<CatenarySolution, TautStartError>,
    chord_m: f64,
) -> Result<f64, TautStartError> {
    let mut least_n = f64::INFINITY;
    let mut length_m = chord_m;
    while length_m <= MAX_CHORDS * chord_m {
        least_n = least_n.min(bottom(length_m)?.tension_bottom_n);
        length_m *= GROWTH;
    }
    Ok(least_n)
}

#[cfg(test)]
#[path = "taut_start_tests.rs"]
mod tests;
