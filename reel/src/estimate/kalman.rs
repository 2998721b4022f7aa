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
//! fixture tests to 1e-9). The covariance update is `P ← P − k s kᵀ` with `k = P hᵀ / s`,
//! symmetrised after every step.
//!
//! Inputs that are not finite are never folded in: a non-finite dGPS value is treated as "no
//! sample", a non-finite accelerometer value skips that row (the step is then a partial update or a
//! pure prediction). [`RelativeAltitudeFilter::rejected_inputs`] counts them.

use nalgebra::{SMatrix, SVector};

use super::{EstimateError, require_positive};

type Vector5 = SVector<f64, 5>;
type Matrix5 = SMatrix<f64, 5, 5>;

/// The filter's standard deviations. `Default` is the paper's tuned set (sec. 4.2.1).
///
/// Process noise (per step): `z` (m), `zdot` (m/s), `zddot` (m/s²), `mu1`, `mu2` (m/s²).
/// Measurement noise: `acc1`, `acc2` (m/s²), `dgps` (m, used only when a dGPS sample exists).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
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
        self.predict();
        if let Some(z) = dgps_dz_m {
            if z.is_finite() {
                self.update_row(&[(0, 1.0)], z, self.r_dgps);
            } else {
                self.rejected_inputs += 1;
            }
        }
        self.update_acc(3, acc1_mps2, self.r_acc1);
        self.update_acc(4, acc2_mps2, self.r_acc2);
        self.symmetrise();
        self.estimate()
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

    /// `x = F x`, `P = F P Fᵀ + Q`, written out for F's structure.
    fn predict(&mut self) {
        let dt = self.dt_s;
        self.x[0] += dt * self.x[1];
        self.x[1] += dt * self.x[2];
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

    /// Accelerometer row: h = e2 + e_bias.
    fn update_acc(&mut self, bias_index: usize, value: f64, r: f64) {
        if value.is_finite() {
            self.update_row(&[(2, 1.0), (bias_index, 1.0)], value, r);
        } else {
            self.rejected_inputs += 1;
        }
    }

    /// A scalar update with the sparse row `h` (pairs of index and coefficient).
    fn update_row(&mut self, h: &[(usize, f64)], z: f64, r: f64) {
        let mut ph = Vector5::zeros();
        let mut hx = 0.0;
        for &(j, c) in h {
            ph += self.p.column(j) * c;
            hx += self.x[j] * c;
        }
        let s: f64 = h.iter().map(|&(j, c)| ph[j] * c).sum::<f64>() + r;
        let k = ph / s;
        self.x += k * (z - hx);
        // P − k s kᵀ = P − (P hᵀ)(P hᵀ)ᵀ / s
        self.p -= k * ph.transpose();
    }

    fn symmetrise(&mut self) {
        for i in 0..5 {
            for j in (i + 1)..5 {
                let m = 0.5 * (self.p[(i, j)] + self.p[(j, i)]);
                self.p[(i, j)] = m;
                self.p[(j, i)] = m;
            }
        }
    }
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
