use super::*;
use proptest::prelude::*;

/// A fresh scratch folder under the target directory's temp (removed at the end of each test).
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("rig-iio-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn write(&self, file: &str, text: &str) {
        std::fs::write(self.0.join(file), text).unwrap();
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn reads_counts_times_the_scale() {
    let d = Scratch::new("values");
    d.write(SCALE_FILE, "0.000598550\n");
    d.write("in_accel_x_raw", "-120\n");
    d.write("in_accel_y_raw", "0\n");
    d.write("in_accel_z_raw", "16384\n");
    let accel = IioAccel::open(&d.0).unwrap();
    assert_eq!(accel.scale_mps2_per_count(), 0.000598550);
    let f = accel.read_mps2().unwrap();
    assert_eq!(f, [-120.0 * 0.000598550, 0.0, 16384.0 * 0.000598550]);
    assert!((f[2] - 9.8066).abs() < 1e-3, "{f:?}");
}

#[test]
fn a_missing_or_bad_scale_is_an_error_naming_the_file() {
    let d = Scratch::new("scale");
    let e = IioAccel::open(&d.0).unwrap_err();
    assert!(matches!(e, IioError::Read { .. }), "{e}");
    assert!(e.to_string().contains("in_accel_scale"), "{e}");
    for bad in ["abc\n", "", "-0.1\n", "0\n", "inf\n", "NaN\n"] {
        d.write(SCALE_FILE, bad);
        let e = IioAccel::open(&d.0).unwrap_err();
        assert!(matches!(e, IioError::Parse { .. }), "{bad:?}: {e}");
        assert!(e.to_string().contains("in_accel_scale"), "{e}");
    }
}

#[test]
fn a_garbage_or_missing_raw_file_is_an_error_naming_it() {
    let d = Scratch::new("garbage");
    d.write(SCALE_FILE, "0.001\n");
    d.write("in_accel_x_raw", "1\n");
    d.write("in_accel_y_raw", "12x\n");
    d.write("in_accel_z_raw", "3\n");
    let accel = IioAccel::open(&d.0).unwrap();
    let e = accel.read_mps2().unwrap_err();
    assert!(e.to_string().contains("in_accel_y_raw"), "{e}");
    assert!(e.to_string().contains("not an integer count"), "{e}");
    std::fs::remove_file(d.0.join("in_accel_z_raw")).unwrap();
    d.write("in_accel_y_raw", "2\n");
    let e = accel.read_mps2().unwrap_err();
    assert!(e.to_string().contains("in_accel_z_raw"), "{e}");
}

#[test]
fn counts_round_and_saturate() {
    let s = MPU9250_2G_SCALE_MPS2_PER_COUNT;
    assert_eq!(counts(9.806_65, s), 16384);
    assert_eq!(counts(-9.806_65, s), -16384);
    assert_eq!(counts(0.6 * s, s), 1);
    assert_eq!(counts(100.0, s), i16::MAX);
    assert_eq!(counts(-100.0, s), i16::MIN);
    assert_eq!(counts(f64::NAN, s), 0);
    assert_eq!(counts(f64::INFINITY, s), i16::MAX);
}

#[test]
fn the_folder_round_trips_through_the_reader_and_is_removed_on_drop() {
    let mut folder = IioAccelFolder::create(MPU9250_2G_SCALE_MPS2_PER_COUNT).unwrap();
    let dir = folder.path().to_owned();
    let accel = IioAccel::open(&dir).unwrap();
    assert_eq!(accel.read_mps2().unwrap(), [0.0; 3]);
    let f = [0.25, -0.2, 9.81];
    folder.write_mps2(f).unwrap();
    let got = accel.read_mps2().unwrap();
    for (g, w) in got.iter().zip(f) {
        assert!(
            (g - w).abs() <= accel.scale_mps2_per_count() / 2.0 + 1e-12,
            "{got:?}"
        );
    }
    // Saturation at ±2 g.
    folder.write_mps2([30.0, -30.0, 0.0]).unwrap();
    let got = accel.read_mps2().unwrap();
    assert_eq!(got[0], 32767.0 * MPU9250_2G_SCALE_MPS2_PER_COUNT);
    assert_eq!(got[1], -32768.0 * MPU9250_2G_SCALE_MPS2_PER_COUNT);
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
    drop(folder);
    assert!(!dir.exists());
}

proptest! {
    #[test]
    fn counts_within_half_a_count_in_range(f in -19.6f64..19.6) {
        let s = MPU9250_2G_SCALE_MPS2_PER_COUNT;
        let c = counts(f, s);
        prop_assert!((f64::from(c) * s - f).abs() <= s / 2.0 + 1e-12);
    }

    #[test]
    fn arbitrary_file_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..32)) {
        let d = Scratch::new("prop");
        std::fs::write(d.0.join("in_accel_x_raw"), &bytes).unwrap();
        let _ = read_counts(&d.0.join("in_accel_x_raw"));
        std::fs::write(d.0.join(SCALE_FILE), &bytes).unwrap();
        if let Ok(s) = read_scale(&d.0.join(SCALE_FILE)) {
            prop_assert!(s.is_finite() && s > 0.0);
        }
    }
}
