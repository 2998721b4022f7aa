//! Lumped-mass tether dynamics in air: MoorDyn's line model with a linearly implicit integrator.
//!
//! ## Frame, units and signs
//!
//! World frame, **z up**, SI units. Node 0 is the **bottom** end (the reel exit), node N the
//! **top** end (the UAV or surrogate attachment); segment `i` joins node `i` and node `i + 1`.
//! Both end nodes are prescribed (position and velocity); the N − 1 inner nodes are free.
//! A segment's tension is positive when it pulls its two nodes together; it can be negative when
//! a slack segment is compressed through its internal damping (MoorDyn does the same).
//! Angles are those of the end segments' chords above the horizontal, positive when the tether
//! rises towards the top end: the arrival angle of segment N − 1, the departure angle of segment 0
//! (negative when the tether leaves the reel downwards).
//!
//! ## Model (MoorDyn-C `Line.cpp`, as `tests/fixtures/tether_dynamic/README.md` lists it)
//!
//! - Unstretched segment length `l = L/N` for every segment; a change of the unstretched length
//!   `L` (the reel paying out or reeling in) rescales every segment uniformly, nodes keep their
//!   positions and velocities. No node is added or removed; the node masses follow `l`, so the
//!   total mass is always `mass_kg_per_m · L`.
//! - Segment tension `T = EA·max(ε, 0) + BA·ε̇`, `ε = |Δr|/l − 1`, `ε̇ = q·Δv/l` (no reel term
//!   `L̇/L`), the damping term applied also when the segment is slack.
//! - Everything is lumped on unstretched lengths, half a segment on each side of a node (end
//!   nodes: half a segment): mass `m·l`, weight `(m − ρ·π·d²/4)·g·l` (down), added mass
//!   `ρ·V·(Ca_n·(I − qqᵀ) + Ca_t·qqᵀ)` with `V = π·d²/4·l`, normal drag `½ρ·Cd_n·d·l·|u_p|·u_p`
//!   and axial drag `½ρ·Cd_t·π·d·l·|u_q|·u_q` on the velocity `u` of the wind relative to the
//!   node, split along the node tangent `q` (the chord between its two neighbours).
//! - End motion over one row interval `[t_k, t_k+1]`: linear between the rows, the end velocity the
//!   forward difference held over the interval, the unstretched length likewise
//!   ([`LumpedMassTether::advance`]).
//! - Initial state: the **discrete** static equilibrium of this chain at rest
//!   ([`LumpedMassTether::in_equilibrium`], see [`equilibrium`]).
//!
//! ## Integrator
//!
//! BDF2 on the inner nodes (implicit Euler for the first step of every row, where the end
//! velocities jump), solved by Newton's method with the exact Jacobian of the segment forces
//! (axial stiffness, geometric stiffness and internal damping); weight, drag and added mass are
//! taken at the current iterate. Each iteration solves `(M − β·C − β²·K)·Δv = β·F − M·(v − v̂)`
//! (β = 2h/3, or h), block tridiagonal with 3×3 blocks, by block Thomas elimination in O(N), no
//! allocation. Steps up to 0.5 ms make one iteration (linearly implicit), longer ones iterate
//! to 1e-10 m. Being L-stable, it is stable at any step; the step is set by the accuracy
//! wanted against MoorDyn (see `docs/tether.md`: 2e-4 s by default).

pub mod equilibrium;
mod integrator;

use nalgebra::Vector3;

/// The line's material and the air it hangs in (MoorDyn's line type and environment).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineProperties {
    /// Mass per unstretched metre, kg/m (> 0).
    pub mass_kg_per_m: f64,
    /// Diameter, m (> 0): drag, buoyancy and added mass.
    pub diameter_m: f64,
    /// Axial stiffness EA, N (> 0).
    pub ea_n: f64,
    /// Internal axial damping BA, N·s (≥ 0; MoorDyn's BA, not a damping ratio).
    pub damping_ns: f64,
    /// Normal drag coefficient (≥ 0), on the diameter.
    pub cd_normal: f64,
    /// Axial drag coefficient (≥ 0), on the circumference π·d.
    pub cd_axial: f64,
    /// Normal added-mass coefficient (≥ 0).
    pub ca_normal: f64,
    /// Axial added-mass coefficient (≥ 0).
    pub ca_axial: f64,
    /// Air density, kg/m³ (≥ 0).
    pub air_density_kg_m3: f64,
    /// Gravitational acceleration, m/s² (≥ 0), acting along −z.
    pub gravity_mps2: f64,
    /// Wind velocity, m/s (world frame; zero = still air).
    pub wind_mps: [f64; 3],
}

impl LineProperties {
    /// Checks every field: finite, mass, diameter and EA positive, the rest non-negative.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        positive("mass_kg_per_m", self.mass_kg_per_m)?;
        positive("diameter_m", self.diameter_m)?;
        positive("ea_n", self.ea_n)?;
        for (name, value) in [
            ("damping_ns", self.damping_ns),
            ("cd_normal", self.cd_normal),
            ("cd_axial", self.cd_axial),
            ("ca_normal", self.ca_normal),
            ("ca_axial", self.ca_axial),
            ("air_density_kg_m3", self.air_density_kg_m3),
            ("gravity_mps2", self.gravity_mps2),
        ] {
            non_negative(name, value)?;
        }
        for value in self.wind_mps {
            finite("wind_mps", value)?;
        }
        Ok(())
    }

    /// Cross-section area π·d²/4, m².
    pub fn area_m2(&self) -> f64 {
        std::f64::consts::FRAC_PI_4 * self.diameter_m * self.diameter_m
    }

    /// Weight per unstretched metre in air, `(mass − ρ·π·d²/4)·g`, N/m (as MoorDyn computes it).
    pub fn weight_n_per_m(&self) -> f64 {
        (self.mass_kg_per_m - self.air_density_kg_m3 * self.area_m2()) * self.gravity_mps2
    }
}

/// Where the two ends are and how much tether is out, at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndPoints {
    /// The bottom end (reel exit, node 0), m.
    pub bottom_m: [f64; 3],
    /// The top end (UAV attachment, node N), m.
    pub top_m: [f64; 3],
    /// Unstretched length between them, m (> 0).
    pub length_m: f64,
}

impl EndPoints {
    fn validate(&self) -> Result<(), DynamicsError> {
        for value in self.bottom_m {
            finite("bottom_m", value)?;
        }
        for value in self.top_m {
            finite("top_m", value)?;
        }
        positive("length_m", self.length_m)
    }
}

/// Why a tether cannot be built or advanced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// An input is NaN or infinite.
    #[error("{name} is not finite ({value})")]
    NonFinite {
        /// The input's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An input is out of its range.
    #[error("{name} must be {expected}, got {value}")]
    OutOfRange {
        /// The input's name.
        name: &'static str,
        /// The range, e.g. "> 0".
        expected: &'static str,
        /// Its value.
        value: f64,
    },
    /// No segment.
    #[error("segments must be >= 1, got 0")]
    NoSegments,
    /// The row interval or the maximum step is not positive and finite.
    #[error("{name} must be > 0 and finite, got {value} s")]
    BadStep {
        /// `dt_s` or `max_step_s`.
        name: &'static str,
        /// Its value, s.
        value: f64,
    },
    /// The discrete static equilibrium has no all-taut solution or did not converge.
    #[error("no static equilibrium of the {segments}-segment chain: {reason}")]
    NoEquilibrium {
        /// Segment count.
        segments: usize,
        /// Why.
        reason: String,
    },
    /// The implicit system is singular or the state left the finite numbers.
    #[error("the tether state diverged at t = {time_s} s (since the start)")]
    Diverged {
        /// Simulated time since the initial state, s.
        time_s: f64,
    },
}

fn finite(name: &'static str, value: f64) -> Result<(), DynamicsError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(DynamicsError::NonFinite { name, value })
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), DynamicsError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(DynamicsError::OutOfRange {
            name,
            expected: "> 0",
            value,
        })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<(), DynamicsError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(DynamicsError::OutOfRange {
            name,
            expected: ">= 0",
            value,
        })
    }
}

/// A lumped-mass tether: its state (node positions and velocities, the unstretched length) and
/// the scratch space of its integrator (allocated once, in the constructor).
#[derive(Debug, Clone)]
pub struct LumpedMassTether {
    props: LineProperties,
    max_step_s: f64,
    time_s: f64,
    length_m: f64,
    pos: Vec<Vector3<f64>>,
    vel: Vec<Vector3<f64>>,
    work: integrator::Workspace,
    iterations: usize,
}

impl LumpedMassTether {
    /// The tether at rest in the discrete static equilibrium of `segments` segments between
    /// `ends`, advanced later with internal steps of at most `max_step_s` (2e-4 s is the
    /// documented choice for tethers like the fixture's, see docs/tether.md).
    pub fn in_equilibrium(
        props: LineProperties,
        segments: usize,
        ends: &EndPoints,
        max_step_s: f64,
    ) -> Result<Self, DynamicsError> {
        props.validate()?;
        ends.validate()?;
        if segments == 0 {
            return Err(DynamicsError::NoSegments);
        }
        if !(max_step_s.is_finite() && max_step_s > 0.0) {
            return Err(DynamicsError::BadStep {
                name: "max_step_s",
                value: max_step_s,
            });
        }
        let shape =
            equilibrium::discrete_equilibrium(ends, segments, props.ea_n, props.weight_n_per_m())?;
        let pos: Vec<Vector3<f64>> = shape.nodes_m.iter().map(|p| Vector3::from(*p)).collect();
        let work = integrator::Workspace::at_rest(&pos);
        Ok(Self {
            props,
            max_step_s,
            time_s: 0.0,
            length_m: ends.length_m,
            pos,
            vel: vec![Vector3::zeros(); segments + 1],
            work,
            iterations: 0,
        })
    }

    /// Advances one row interval of `dt_s` seconds: the ends move linearly from where they are
    /// to `next`, with the forward-difference velocities held over the interval, and the
    /// unstretched length likewise. Afterwards the end nodes keep those velocities (the
    /// backward difference at the new row), as in MoorDyn. The interval is split into the
    /// fewest equal internal steps no longer than `max_step_s`.
    pub fn advance(&mut self, next: &EndPoints, dt_s: f64) -> Result<(), DynamicsError> {
        next.validate()?;
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(DynamicsError::BadStep {
                name: "dt_s",
                value: dt_s,
            });
        }
        let n = self.segments();
        let bottom = Vector3::from(next.bottom_m);
        let top = Vector3::from(next.top_m);
        let ramp = integrator::EndRamp {
            bottom_start_m: self.pos[0],
            bottom_mps: (bottom - self.pos[0]) / dt_s,
            top_start_m: self.pos[n],
            top_mps: (top - self.pos[n]) / dt_s,
            length_start_m: self.length_m,
            length_mps: (next.length_m - self.length_m) / dt_s,
        };
        let steps = (dt_s / self.max_step_s - 1e-9).ceil().max(1.0) as usize;
        self.work.restart();
        let h = dt_s / steps as f64;
        for k in 1..=steps {
            let tau = h * k as f64;
            self.iterations += integrator::step(
                &self.props,
                &ramp,
                tau,
                h,
                &mut self.pos,
                &mut self.vel,
                &mut self.work,
            );
            if !self
                .pos
                .iter()
                .chain(&self.vel)
                .all(|v| v.iter().all(|c| c.is_finite()))
            {
                return Err(DynamicsError::Diverged {
                    time_s: self.time_s + tau,
                });
            }
        }
        // Hit the row exactly (no rounding drift of the ends or of L).
        self.pos[0] = bottom;
        self.pos[n] = top;
        self.length_m = next.length_m;
        self.time_s += dt_s;
        Ok(())
    }

    /// Newton iterations made since the start (a cost figure: each is one O(N) solve).
    pub fn newton_iterations(&self) -> usize {
        self.iterations
    }

    /// Segment count N.
    pub fn segments(&self) -> usize {
        self.pos.len() - 1
    }

    /// The line's properties.
    pub fn properties(&self) -> &LineProperties {
        &self.props
    }

    /// Simulated time since the initial state, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Unstretched length, m.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// Total mass of the nodes (half segments at the ends), kg: always `mass_kg_per_m · L`.
    pub fn total_mass_kg(&self) -> f64 {
        let n = self.segments();
        let l = self.length_m / n as f64;
        let inner = (n - 1) as f64 * self.props.mass_kg_per_m * l;
        inner + self.props.mass_kg_per_m * l
    }

    /// Node `i`'s position, m (0 = bottom end, N = top end).
    pub fn node_position_m(&self, i: usize) -> [f64; 3] {
        self.pos[i].into()
    }

    /// Node `i`'s velocity, m/s.
    pub fn node_velocity_mps(&self, i: usize) -> [f64; 3] {
        self.vel[i].into()
    }

    /// The tension of segment `i`, N (`EA·max(ε,0) + BA·ε̇`; negative = slack and compressed
    /// through its damping).
    pub fn segment_tension_n(&self, i: usize) -> f64 {
        let l = self.length_m / self.segments() as f64;
        integrator::segment_tension_n(
            &self.props,
            l,
            &self.pos[i],
            &self.pos[i + 1],
            &self.vel[i],
            &self.vel[i + 1],
        )
    }

    /// Tension of the top segment (attached at the UAV end), N.
    pub fn tension_top_n(&self) -> f64 {
        self.segment_tension_n(self.segments() - 1)
    }

    /// Tension of the bottom segment (attached at the reel exit), N.
    pub fn tension_bottom_n(&self) -> f64 {
        self.segment_tension_n(0)
    }

    /// Arrival angle: the top segment's chord above the horizontal, rad.
    pub fn arrival_angle_rad(&self) -> f64 {
        let n = self.segments();
        chord_angle_rad(&self.pos[n - 1], &self.pos[n])
    }

    /// Departure angle: the bottom segment's chord above the horizontal, rad (negative when the
    /// tether leaves the reel downwards).
    pub fn departure_angle_rad(&self) -> f64 {
        chord_angle_rad(&self.pos[0], &self.pos[1])
    }

    /// Mechanical energy of the nodes, J: kinetic (node masses, without added mass), elastic
    /// (taut segments, `½·EA·l·ε²`) and gravitational (weight in air, from z = 0).
    pub fn energy_j(&self) -> f64 {
        let n = self.segments();
        let l = self.length_m / n as f64;
        let p = &self.props;
        let mut energy = 0.0;
        for i in 0..=n {
            let share = if i == 0 || i == n { 0.5 } else { 1.0 };
            let m = p.mass_kg_per_m * l * share;
            energy += 0.5 * m * self.vel[i].norm_squared();
            energy += p.weight_n_per_m() * l * share * self.pos[i].z;
        }
        for i in 0..n {
            let strain = ((self.pos[i + 1] - self.pos[i]).norm() / l - 1.0).max(0.0);
            energy += 0.5 * p.ea_n * l * strain * strain;
        }
        energy
    }
}

fn chord_angle_rad(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let d = b - a;
    d.z.atan2(d.x.hypot(d.y))
}

#[cfg(test)]
mod tests;
