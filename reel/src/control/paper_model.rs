//! The reference length model the catenary controller uses by default: the paper's model from
//! [`crate::reference::reference_length_m`] (eqs. 4, 5 and the 1.1–1.3 blend), adapted to the
//! controller's [`super::ReferenceModel`] signature.

/// [`crate::reference::reference_length_m`], None where it returns an error (Δz ≤ 0, Δr < 0,
/// non-finite input).
pub fn paper_reference_length_m(dr_m: f64, dz_m: f64) -> Option<f64> {
    crate::reference::reference_length_m(dr_m, dz_m).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An independent copy of eqs. 4, 5 and the blend, to check the wiring.
    fn eqs_4_5(dr_m: f64, dz_m: f64) -> f64 {
        let x = dr_m / dz_m;
        let third = dz_m * (0.9964 + x * (0.1514 + x * (0.4674 - x * 0.1280)));
        let second = dz_m * (0.9748 + x * (0.2615 + x * 0.2370));
        let w = ((x - 1.1) / 0.2).clamp(0.0, 1.0);
        (1.0 - w) * third + w * second
    }

    #[test]
    fn is_the_papers_model() {
        for (dr, dz) in [
            (2.3, 5.0),
            (0.0, 3.0),
            (6.0, 5.0),
            (12.0, 5.0),
            (20.0, 60.0),
        ] {
            let got = paper_reference_length_m(dr, dz).unwrap();
            assert!((got - eqs_4_5(dr, dz)).abs() < 1e-9, "{dr} {dz}");
        }
        assert_eq!(paper_reference_length_m(1.0, 0.0), None);
        assert_eq!(paper_reference_length_m(-1.0, 2.0), None);
        assert_eq!(paper_reference_length_m(f64::NAN, 1.0), None);
    }
}
