//! The 5-state relative-altitude Kalman filter of eqs. 6–9.
//!
//! Model (dt = the filter period, 0.01 s at 100 Hz):
//!
//! ```text
//! x = [Δz, Δż, Δz̈, μ1, μ2]
//! F = [1 dt 0 0 0; 0 1 dt 0 0; 0 0 1 0 0; 0 0 0 1 0; 0 0 0 0 1]          (eq. 6)
//! Q = diag(σz², σż², σz̈², σμ1², σμ2²)                                       (eq. 7)
//! H = [1 0 0 0 0; 0 0 1 1 0; 0 0 1 0 1],  R = diag(σdGPS², σacc1², σacc2²)    (eqs. 8, 9)
//! ```
//!
//! Each [`RelativeAltitudeFilter::step`] predicts (`x = F x`, `P = F P Fᵀ + Q`) and then updates.
//! The paper sets σdGPS = ∞ between dGPS samples; here that is implemented, as in the fixtures, by
//! updating with only the two accelerometer rows — no infinity ever enters the arithmetic.
//!
//! Because R is diagonal, the update is done as one scalar update per measurement row, in the order
//! dGPS, acc1, acc2. This is algebraically identical to the batch update with the stacked H and R
//! (no matrix inverse, no allocation; agreement with filterpy's batch update is pinned by the
//! fixture tests to 1e-9). The covariance update is `P ← P − k s kᵀ` with `k = P hᵀ / s`, of
//! which only the upper triangle is computed and mirrored, so P stays exactly symmetric.
//!
//! Inputs that are not finite are never folded in: a non-finite dGPS value is treated as "no
//! sample", a non-finite accelerometer value skips that row (the step is then a partial update or a
//! pure prediction). [`RelativeAltitudeFilter::rejected_inputs`] counts them.

use nalgebra::{SMatrix, SVector};

use super::{EstimateError, require_positive};

type Vector5 = SVector<f64, 5>;
pub(crate) type Matrix5 = SMatrix<f64, 5, 5>;

/// The filter's standard deviations. `Default` is the paper's tuned set (sec. 4.2.1).
///
/// Process noise (per step): `z` (m), `zdot` (m/s), `zddot` (m/s²), `mu1`, `mu2` (m/s²).
/// Measurement noise: `acc1`, `acc2` (m/s²), `dgps` (m, used only when a dGPS sample exists).
///
/// Deserialises from a table with the field names below (missing ones take the paper's values,
/// unknown ones are rejected); `rig estimate --filter` files use the `sigma_*` names instead.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KalmanSigmas {
    /// σz: process noise on Δz (m).
    pub z: f64,
    /// σż: process noise on Δż (m/s).
    pub zdot: f64,
    /// σz̈: process noise on Δz̈ (m/s²).
    pub zddot: f64,
    /// σμ1: process noise on accelerometer 1's bias (m/s²).
    pub mu1: f64,
    /// σμ2: process noise on accelerometer 2's bias (m/s²).
    pub mu2: f64,
    /// σAcc1: measurement noise of accelerometer 1 (m/s²).
    pub acc1: f64,
    /// σAcc2: measurement noise of accelerometer 2 (m/s²).
    pub acc2: f64,
    /// σdGPS: measurement noise of a dGPS (or de-rated MoCap) Δz sample (m).
    pub dgps: f64,
}

impl Default for KalmanSigmas {
    /// The paper's Twiddle-tuned values (sec. 4.2.1).
    fn default() -> Self {
        KalmanSigmas {
            z: 0.0133,
            zdot: 8.66e-08,
            zddot: 0.453,
            mu1: 1.473,
            mu2: 0.0146,
            acc1: 112.94,
            acc2: 91.105,
            dgps: 0.01,
        }
    }
}

impl KalmanSigmas {
    /// The eight names, in the order of [`KalmanSigmas::to_array`], as used in TOML files with a
    /// `sigma_` prefix.
    pub const NAMES: [&'static str; 8] = [
        "sigma_z",
        "sigma_zdot",
        "sigma_zddot",
        "sigma_mu1",
        "sigma_mu2",
        "sigma_acc1",
        "sigma_acc2",
        "sigma_dgps",
    ];

    /// The values as `[z, zdot, zddot, mu1, mu2, acc1, acc2, dgps]`.
    pub fn to_array(&self) -> [f64; 8] {
        [
            self.z, self.zdot, self.zddot, self.mu1, self.mu2, self.acc1, self.acc2, self.dgps,
        ]
    }

    /// The inverse of [`KalmanSigmas::to_array`].
    pub fn from_array(a: [f64; 8]) -> Self {
        KalmanSigmas {
            z: a[0],
            zdot: a[1],
            zddot: a[2],
            mu1: a[3],
            mu2: a[4],
            acc1: a[5],
            acc2: a[6],
            dgps: a[7],
        }
    }

    /// Every standard deviation must be finite and strictly positive.
    pub fn validate(&self) -> Result<(), EstimateError> {
        for (name, value) in Self::NAMES.iter().zip(self.to_array()) {
            require_positive(name, value)?;
        }
        Ok(())
    }
}

/// One step's estimate (the state after the update).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AltitudeEstimate {
    /// Estimated Δz (m), UAV above the reel positive.
    pub dz_m: f64,
    /// Estimated Δż (m/s).
    pub dz_dot_mps: f64,
    /// Estimated Δz̈ (m/s²).
    pub dz_ddot_mps2: f64,
    /// Estimated bias of accelerometer 1 (m/s²).
    pub mu1_mps2: f64,
    /// Estimated bias of accelerometer 2 (m/s²).
    pub mu2_mps2: f64,
}

/// The 5-state relative-altitude Kalman filter (eqs. 6–9); see the module docs.
#[derive(Debug, Clone)]
pub struct RelativeAltitudeFilter {
    x: Vector5,
    p: Matrix5,
    q_diag: [f64; 5],
    r_dgps: f64,
    r_acc1: f64,
    r_acc2: f64,
    dt_s: f64,
    rejected_inputs: u64,
}

impl RelativeAltitudeFilter {
    /// A filter with state `[initial_dz_m, 0, 0, 0, 0]` and covariance P0 = I (as the fixtures).
    ///
    /// Errors when a sigma or `dt_s` is not finite and positive, or `initial_dz_m` is not finite.
    pub fn new(sigmas: &KalmanSigmas, dt_s: f64, initial_dz_m: f64) -> Result<Self, EstimateError> {
        sigmas.validate()?;
        require_positive("dt_s", dt_s)?;
        if !initial_dz_m.is_finite() {
            return Err(EstimateError::InvalidParameter {
                name: "initial_dz_m",
                value: initial_dz_m,
                reason: "must be finite",
            });
        }
        let mut x = Vector5::zeros();
        x[0] = initial_dz_m;
        Ok(RelativeAltitudeFilter {
            x,
            p: Matrix5::identity(),
            q_diag: [
                sigmas.z * sigmas.z,
                sigmas.zdot * sigmas.zdot,
                sigmas.zddot * sigmas.zddot,
                sigmas.mu1 * sigmas.mu1,
                sigmas.mu2 * sigmas.mu2,
            ],
            r_dgps: sigmas.dgps * sigmas.dgps,
            r_acc1: sigmas.acc1 * sigmas.acc1,
            r_acc2: sigmas.acc2 * sigmas.acc2,
            dt_s,
            rejected_inputs: 0,
        })
    }

    /// One filter period: predict, then update with the dGPS sample if there is one and with the
    /// two accelerometer readings. Returns the state after the update.
    pub fn step(
        &mut self,
        dgps_dz_m: Option<f64>,
        acc1_mps2: f64,
        acc2_mps2: f64,
    ) -> AltitudeEstimate {
        let mut gains = StepGains::default();
        self.step_recording(dgps_dz_m, acc1_mps2, acc2_mps2, &mut gains);
        self.estimate()
    }

    /// [`Self::step`], also recording the gains used (for [`Self::step_with_gains`]).
    pub(crate) fn step_recording(
        &mut self,
        dgps_dz_m: Option<f64>,
        acc1_mps2: f64,
        acc2_mps2: f64,
        gains: &mut StepGains,
    ) {
        self.predict_state();
        self.predict_covariance();
        gains.rows = 0;
        if let Some(z) = dgps_dz_m {
            if z.is_finite() {
                gains.k[0] = self.gain(&H_DGPS, self.r_dgps);
                self.apply(&H_DGPS, z, &gains.k[0]);
                gains.rows |= 1;
            } else {
                self.rejected_inputs += 1;
            }
        }
        for (row, (h, z, r)) in [
            (&H_ACC1, acc1_mps2, self.r_acc1),
            (&H_ACC2, acc2_mps2, self.r_acc2),
        ]
        .into_iter()
        .enumerate()
        {
            if z.is_finite() {
                gains.k[row + 1] = self.gain(h, r);
                self.apply(h, z, &gains.k[row + 1]);
                gains.rows |= 2 << row;
            } else {
                self.rejected_inputs += 1;
            }
        }
    }

    /// A step that reuses gains recorded by [`Self::step_recording`] from the same covariance and
    /// the same set of finite inputs: the state comes out bitwise identical to a full step, but
    /// the covariance is left alone (the caller restores it). Used by Twiddle's cost runs.
    pub(crate) fn step_with_gains(
        &mut self,
        dgps_dz_m: Option<f64>,
        acc1_mps2: f64,
        acc2_mps2: f64,
        gains: &StepGains,
    ) {
        self.predict_state();
        if let Some(z) = dgps_dz_m
            && gains.rows & 1 != 0
        {
            self.apply(&H_DGPS, z, &gains.k[0]);
        }
        if gains.rows & 2 != 0 {
            self.apply(&H_ACC1, acc1_mps2, &gains.k[1]);
        }
        if gains.rows & 4 != 0 {
            self.apply(&H_ACC2, acc2_mps2, &gains.k[2]);
        }
    }

    /// Δz of the current state.
    pub(crate) fn dz_m(&self) -> f64 {
        self.x[0]
    }

    /// The covariance as a value (for Twiddle's gain cache).
    pub(crate) fn covariance_matrix(&self) -> Matrix5 {
        self.p
    }

    /// Replaces the covariance (for Twiddle's gain cache).
    pub(crate) fn set_covariance_matrix(&mut self, p: Matrix5) {
        self.p = p;
    }

    /// The current state as an estimate.
    pub fn estimate(&self) -> AltitudeEstimate {
        AltitudeEstimate {
            dz_m: self.x[0],
            dz_dot_mps: self.x[1],
            dz_ddot_mps2: self.x[2],
            mu1_mps2: self.x[3],
            mu2_mps2: self.x[4],
        }
    }

    /// The state covariance P (row-major 5×5, state order as the module docs).
    pub fn covariance(&self) -> [[f64; 5]; 5] {
        let mut out = [[0.0; 5]; 5];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = self.p[(i, j)];
            }
        }
        out
    }

    /// The filter period (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// How many inputs were not finite and were left out of the update.
    pub fn rejected_inputs(&self) -> u64 {
        self.rejected_inputs
    }

    /// `x = F x`.
    fn predict_state(&mut self) {
        let dt = self.dt_s;
        self.x[0] += dt * self.x[1];
        self.x[1] += dt * self.x[2];
    }

    /// `P = F P Fᵀ + Q`, written out for F's structure.
    fn predict_covariance(&mut self) {
        let dt = self.dt_s;
        // P ← F P: row 0 += dt·row 1, then row 1 += dt·row 2 (rows 1 and 2 read before change).
        for j in 0..5 {
            let p1 = self.p[(1, j)];
            let p2 = self.p[(2, j)];
            self.p[(0, j)] += dt * p1;
            self.p[(1, j)] += dt * p2;
        }
        // P ← P Fᵀ: column 0 += dt·column 1, then column 1 += dt·column 2.
        for i in 0..5 {
            let p1 = self.p[(i, 1)];
            let p2 = self.p[(i, 2)];
            self.p[(i, 0)] += dt * p1;
            self.p[(i, 1)] += dt * p2;
        }
        for (i, q) in self.q_diag.iter().enumerate() {
            self.p[(i, i)] += q;
        }
    }

    /// The gain `k = P hᵀ / s` of a scalar row `h` (indices whose coefficient is 1) with noise
    /// variance `r`, and the covariance update `P ← P − k (P hᵀ)ᵀ`. Only the upper triangle is
    /// computed and mirrored, so P stays exactly symmetric.
    #[allow(clippy::needless_range_loop)] // triangular index arithmetic reads best as indices
    fn gain(&mut self, h: &[usize], r: f64) -> [f64; 5] {
        let mut ph = [0.0; 5];
        for &j in h {
            for (i, v) in ph.iter_mut().enumerate() {
                *v += self.p[(i, j)];
            }
        }
        let s = h.iter().map(|&j| ph[j]).sum::<f64>() + r;
        let k = ph.map(|v| v / s);
        for i in 0..5 {
            for j in i..5 {
                let v = self.p[(i, j)] - k[i] * ph[j];
                self.p[(i, j)] = v;
                self.p[(j, i)] = v;
            }
        }
        k
    }

    /// `x ← x + k (z − h x)`.
    fn apply(&mut self, h: &[usize], z: f64, k: &[f64; 5]) {
        let hx: f64 = h.iter().map(|&j| self.x[j]).sum();
        let innovation = z - hx;
        for (i, ki) in k.iter().enumerate() {
            self.x[i] += ki * innovation;
        }
    }
}

/// Measurement rows (the state indices with coefficient 1): dGPS, accelerometer 1, 2 (eq. 8).
const H_DGPS: [usize; 1] = [0];
const H_ACC1: [usize; 2] = [2, 3];
const H_ACC2: [usize; 2] = [2, 4];

/// The gains one step applied: `k[0]` dGPS, `k[1]` acc1, `k[2]` acc2; `rows` bit i set when
/// row i was applied.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct StepGains {
    pub(crate) k: [[f64; 5]; 3],
    pub(crate) rows: u8,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters() {
        let bad = KalmanSigmas {
            acc1: 0.0,
            ..KalmanSigmas::default()
        };
        assert!(RelativeAltitudeFilter::new(&bad, 0.01, 0.0).is_err());
        let nan = KalmanSigmas {
            z: f64::NAN,
            ..KalmanSigmas::default()
        };
        assert!(RelativeAltitudeFilter::new(&nan, 0.01, 0.0).is_err());
        let ok = KalmanSigmas::default();
        assert!(RelativeAltitudeFilter::new(&ok, 0.0, 0.0).is_err());
        assert!(RelativeAltitudeFilter::new(&ok, 0.01, f64::INFINITY).is_err());
        assert!(RelativeAltitudeFilter::new(&ok, 0.01, 5.0).is_ok());
    }

    #[test]
    fn non_finite_inputs_are_skipped_and_counted() {
        let s = KalmanSigmas::default();
        let mut f = RelativeAltitudeFilter::new(&s, 0.01, 5.0).unwrap();
        let e = f.step(Some(f64::NAN), f64::INFINITY, f64::NAN);
        assert_eq!(f.rejected_inputs(), 3);
        assert!(e.dz_m.is_finite() && e.dz_dot_mps.is_finite());
        assert_eq!(e.dz_m, 5.0); // a pure prediction from rest
    }

    #[test]
    fn converges_to_a_constant_altitude_and_bias() {
        let s = KalmanSigmas {
            z: 0.002,
            zdot: 0.01,
            zddot: 0.5,
            mu1: 0.001,
            mu2: 0.001,
            acc1: 0.05,
            acc2: 0.03,
            dgps: 0.01,
        };
        let mut f = RelativeAltitudeFilter::new(&s, 0.01, 4.0).unwrap();
        let mut e = AltitudeEstimate::default();
        for k in 0..20_000 {
            let dgps = (k % 25 == 0).then_some(5.0);
            e = f.step(dgps, 0.3, -0.2);
        }
        assert!((e.dz_m - 5.0).abs() < 1e-3, "{e:?}");
        assert!(e.dz_dot_mps.abs() < 1e-3, "{e:?}");
        assert!((e.mu1_mps2 - 0.3).abs() < 1e-2, "{e:?}");
        assert!((e.mu2_mps2 + 0.2).abs() < 1e-2, "{e:?}");
        let p = f.covariance();
        for (i, row) in p.iter().enumerate() {
            assert!(row[i] > 0.0);
            for (j, v) in row.iter().enumerate() {
                assert_eq!(*v, p[j][i]);
            }
        }
    }
}
