//! The elastic catenary's closed-form equations, written so that they stay accurate for every
//! sign of the end forces and for a horizontal tension near zero.
//!
//! Arc length `s` is unstretched and runs from the bottom end (reel exit). With horizontal
//! tension `H ≥ 0`, vertical tension `V(s) = v_bottom + w·s` and `T(s) = √(H² + V²)`:
//!
//! ```text
//! x(s) = H/w · [asinh(V(s)/H) − asinh(v_bottom/H)] + H·s/EA
//! z(s) = (T(s) − T(0))/w                         + (v_bottom·s + w·s²/2)/EA
//! ```
//!
//! These are ∂Φ/∂H and ∂Φ/∂V_top of the convex complementary energy
//! `Φ = ∫ T ds + ∫ T²/(2EA) ds`, which is why the Jacobian is symmetric and Newton's method with
//! a line search on `Φ − H·dr − V_top·dz` converges from any start.

/// One hanging segment: horizontal tension, the vertical tension at its lower end (positive up),
/// its unstretched length and the weight per length.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Segment {
    /// Horizontal tension H, N (≥ 0).
    pub h_n: f64,
    /// Vertical tension at the segment's start, N (positive: the tether pulls the start up).
    pub v_start_n: f64,
    /// Unstretched length, m.
    pub length_m: f64,
    /// Weight per unstretched length, N/m.
    pub w_n_per_m: f64,
    /// Axial stiffness, N.
    pub ea_n: f64,
}

impl Segment {
    /// The segment's weight, N: the exact difference `V_end − V_start`. Differences of the
    /// vertical tensions always use this, never `v_end − v_start`, which loses the digits of a
    /// small weight under a large tension.
    pub fn weight_n(&self) -> f64 {
        self.w_n_per_m * self.length_m
    }

    /// Vertical tension at the segment's end, N.
    pub fn v_end_n(&self) -> f64 {
        self.v_start_n + self.weight_n()
    }

    /// `asinh(V_end/H) − asinh(V_start/H)` without cancellation; finite for H > 0.
    pub fn asinh_difference(&self) -> f64 {
        let (h, va, vb) = (self.h_n, self.v_start_n, self.v_end_n());
        let dv = self.weight_n();
        if va >= 0.0 {
            let (p, q) = (h.hypot(vb), h.hypot(va));
            (dv * (1.0 + (vb + va) / (p + q)) / (va + q)).ln_1p()
        } else if vb <= 0.0 {
            let (p, q) = (h.hypot(vb), h.hypot(va));
            (dv * (1.0 - (vb + va) / (p + q)) / (-vb + p)).ln_1p()
        } else {
            (vb / h).asinh() + (-va / h).asinh()
        }
    }

    /// The end point relative to the start, `(x, z)` in metres, including the stretch.
    pub fn end_offset_m(&self) -> (f64, f64) {
        let (h, va, vb) = (self.h_n, self.v_start_n, self.v_end_n());
        let (p, q) = (h.hypot(vb), h.hypot(va));
        let x_geo = if h > 0.0 {
            h / self.w_n_per_m * self.asinh_difference()
        } else {
            0.0
        };
        let z_geo = if p + q > 0.0 {
            self.length_m * (vb + va) / (p + q)
        } else {
            0.0
        };
        let stretch = self.length_m / self.ea_n;
        (x_geo + h * stretch, z_geo + 0.5 * (va + vb) * stretch)
    }

    /// The stretched length, m: `L + ∫ T ds / EA`.
    pub fn stretched_length_m(&self) -> f64 {
        self.length_m + self.tension_integral() / self.ea_n
    }

    /// `∫ T ds` over the segment, N·m.
    fn tension_integral(&self) -> f64 {
        let (h, va, vb) = (self.h_n, self.v_start_n, self.v_end_n());
        let (p, q) = (h.hypot(vb), h.hypot(va));
        let log_term = if h > 0.0 {
            h * h * self.asinh_difference()
        } else {
            0.0
        };
        // V·T from the start to the end, without cancellation when both ends pull the same way.
        let vt_difference = if va >= 0.0 || vb <= 0.0 {
            let dv = self.weight_n();
            vb * dv * (vb + va) / (p + q) + q * dv
        } else {
            vb * p - va * q
        };
        (vt_difference + log_term) / (2.0 * self.w_n_per_m)
    }

    /// The complementary energy Φ, N·m (convex in H and V).
    pub fn energy(&self) -> f64 {
        let (h, va, vb) = (self.h_n, self.v_start_n, self.v_end_n());
        let quadratic = self.length_m * (h * h + (vb * vb + vb * va + va * va) / 3.0);
        self.tension_integral() + quadratic / (2.0 * self.ea_n)
    }

    /// The Jacobian of `end_offset_m` with respect to (H, V_end) at fixed length:
    /// `[[∂x/∂H, ∂x/∂V], [∂z/∂H, ∂z/∂V]]` (symmetric: `∂x/∂V = ∂z/∂H`).
    #[cfg(test)]
    pub fn jacobian(&self) -> [[f64; 2]; 2] {
        self.end_offset_and_jacobian().1
    }

    /// `end_offset_m` and `jacobian` in one pass (the solver's inner loop; H > 0).
    pub fn end_offset_and_jacobian(&self) -> ((f64, f64), [[f64; 2]; 2]) {
        let (h, va, vb) = (self.h_n, self.v_start_n, self.v_end_n());
        let (w, stretch, dv) = (self.w_n_per_m, self.length_m / self.ea_n, self.weight_n());
        let (p, q) = (h.hypot(vb), h.hypot(va));
        let asinh_difference = self.asinh_difference();
        let p_minus_q = dv * (vb + va) / (p + q);
        let inv_diff = -p_minus_q / (p * q); // 1/p − 1/q
        let sin_diff = vb / p - va / q;
        let dx_dh = (asinh_difference - sin_diff) / w + stretch;
        let dx_dv = h / w * inv_diff;
        let dz_dv = sin_diff / w + stretch;
        let x = h / w * asinh_difference + h * stretch;
        let z = self.length_m * (vb + va) / (p + q) + 0.5 * (va + vb) * stretch;
        ((x, z), [[dx_dh, dx_dv], [dx_dv, dz_dv]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segment(h: f64, va: f64) -> Segment {
        Segment {
            h_n: h,
            v_start_n: va,
            length_m: 12.0,
            w_n_per_m: 0.7,
            ea_n: 3.0e4,
        }
    }

    /// The stable asinh difference equals the naive one where the naive one is accurate.
    #[test]
    fn asinh_difference_matches_naive_form() {
        for &(h, va) in &[
            (3.0, 2.0),
            (3.0, -20.0),
            (0.5, -4.0),
            (2.0, -1.0),
            (10.0, 0.0),
        ] {
            let s = segment(h, va);
            let naive = (s.v_end_n() / h).asinh() - (va / h).asinh();
            assert!((s.asinh_difference() - naive).abs() < 1e-13, "{h} {va}");
        }
    }

    /// The Jacobian agrees with central differences of the end offset, and the end offset with
    /// central differences of the energy (the gradient structure the solver relies on).
    #[test]
    fn jacobian_and_energy_gradient_match_finite_differences() {
        for &(h, va) in &[(3.0, 2.0), (3.0, -20.0), (0.5, -4.0), (8.0, -6.0)] {
            let s = segment(h, va);
            let j = s.jacobian();
            let e = 1e-6;
            let at = |dh: f64, dv: f64| segment(h + dh, va + dv);
            let (xh1, zh1) = at(e, 0.0).end_offset_m();
            let (xh0, zh0) = at(-e, 0.0).end_offset_m();
            let (xv1, zv1) = at(0.0, e).end_offset_m();
            let (xv0, zv0) = at(0.0, -e).end_offset_m();
            let fd = [
                [(xh1 - xh0) / (2.0 * e), (xv1 - xv0) / (2.0 * e)],
                [(zh1 - zh0) / (2.0 * e), (zv1 - zv0) / (2.0 * e)],
            ];
            for r in 0..2 {
                for c in 0..2 {
                    assert!((j[r][c] - fd[r][c]).abs() < 1e-6, "{h} {va} [{r}][{c}]");
                }
            }
            let (x, z) = s.end_offset_m();
            let ((fx, fz), _) = s.end_offset_and_jacobian();
            assert!((fx - x).abs() < 1e-14 && (fz - z).abs() < 1e-14);
            let dphi_dh = (at(e, 0.0).energy() - at(-e, 0.0).energy()) / (2.0 * e);
            let dphi_dv = (at(0.0, e).energy() - at(0.0, -e).energy()) / (2.0 * e);
            assert!((dphi_dh - x).abs() < 1e-5 && (dphi_dv - z).abs() < 1e-5);
        }
    }
}
