//! The benchmark input of `rig estimate`: 600 s at 100 Hz (60 000 rows) of a slow heave with a
//! ripple, dGPS at 4 Hz, two accelerometers. Shared by the criterion bench (`benches/samples.rs`)
//! and `examples/estimate_trace.rs`, which writes it to a file for hyperfine, callgrind and the
//! filterpy comparison (`benches/estimate_filterpy.py`; see docs/estimator.md, "Performance").

/// The trace CSV text (`t_s,dgps_dz_m,acc1_mps2,acc2_mps2`, about 2.6 MB).
pub fn trace_600s() -> String {
    let mut text = String::from("t_s,dgps_dz_m,acc1_mps2,acc2_mps2\n");
    for i in 0..60_000u32 {
        let t = i as f64 * 0.01;
        let z = 3.0 + 0.5 * (0.6 * t).sin();
        let ripple = (t * 37.0).sin() * 0.02;
        let dgps = if i.is_multiple_of(25) {
            format!("{}", z + ripple)
        } else {
            String::new()
        };
        let acc1 = -0.18 * (0.6 * t).sin() + 0.05 * (t * 53.0).sin();
        let acc2 = 0.05 * (t * 71.0).cos();
        text += &format!("{t},{dgps},{acc1},{acc2}\n");
    }
    text
}
