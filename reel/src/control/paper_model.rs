//! The reference length model the catenary controller uses by default.
//!
//! INTERIM: `reel::reference::reference_length_m` (eqs. 4, 5 and the 1.1–1.3 blend) is being
//! written by another engineer. Until it is on main this file carries a private copy so that
//! [`crate::control::CatenaryController::new`] works; once it lands this function becomes a thin
//! wrapper around it (a one-line change, nothing else in the controller changes).

const C: [f64; 4] = [0.9964, 0.1514, 0.4674, -0.1280];
const D: [f64; 3] = [0.9748, 0.2615, 0.2370];

/// The paper's reference tether length (m) for `dr_m` ≥ 0 and `dz_m` > 0; None outside its domain
/// or for non-finite input. Third-order model (eq. 4) for Δr/Δz ≤ 1.1, second-order (eq. 5) for
/// Δr/Δz ≥ 1.3, linear blend between.
pub fn paper_reference_length_m(dr_m: f64, dz_m: f64) -> Option<f64> {
    if !(dr_m.is_finite() && dz_m.is_finite() && dr_m >= 0.0 && dz_m > 0.0) {
        return None;
    }
    let x = dr_m / dz_m;
    let third = dz_m * (C[0] + x * (C[1] + x * (C[2] + x * C[3])));
    let second = dz_m * (D[0] + x * (D[1] + x * D[2]));
    let l = if x <= 1.1 {
        third
    } else if x >= 1.3 {
        second
    } else {
        let w = (x - 1.1) / 0.2;
        (1.0 - w) * third + w * second
    };
    Some(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_the_recommended_ratio() {
        // Δr/Δz = 0.46 at Δz = 5 m: 5·(0.9964 + 0.1514·0.46 + 0.4674·0.46² − 0.128·0.46³)
        let want = 5.0 * (0.9964 + 0.1514 * 0.46 + 0.4674 * 0.2116 - 0.128 * 0.097336);
        assert!((paper_reference_length_m(2.3, 5.0).unwrap() - want).abs() < 1e-12);
        assert_eq!(paper_reference_length_m(1.0, 0.0), None);
        assert_eq!(paper_reference_length_m(f64::NAN, 1.0), None);
    }

    #[test]
    fn blend_is_continuous() {
        let dz = 4.0;
        for x in [1.1, 1.3] {
            let a = paper_reference_length_m(dz * (x - 1e-9), dz).unwrap();
            let b = paper_reference_length_m(dz * (x + 1e-9), dz).unwrap();
            assert!((a - b).abs() < 1e-6);
        }
    }
}
