//! IMU 1 over Linux IIO: the BeagleBone Blue's MPU-9250 accelerometer as a sysfs device folder,
//! read by [`IioAccel`], and the same folder written by `rig plant` ([`IioAccelFolder`]).
//!
//! The folder follows the Linux IIO ABI (`Documentation/ABI/testing/sysfs-bus-iio`):
//! `in_accel_x_raw`, `in_accel_y_raw`, `in_accel_z_raw` hold signed integer counts, and
//! `in_accel_scale` the factor in m/s² per count (`value_mps2 = raw · scale`; the IIO ABI's
//! accelerometer unit is m/s²). Each file holds one number and a newline, as sysfs prints it.
//! The scale is read once when the reader opens; the raw files on every poll.
//!
//! Frames and units: the sensor's own axes, specific force in m/s² (≈ +9.81 on z at rest, the
//! board flat); the hw backend takes the sensor frame as the platform frame, as for IMU 2.
//!
//! The writer replaces each raw file atomically (a temporary file in the same folder, then a
//! rename), so a reader never sees half a number; its folder is a fresh `rig-imu1-PID-N` in
//! `/dev/shm` (tmpfs) when possible, else in the system's temporary directory, and is removed
//! when the writer is dropped (a process killed by SIGKILL leaves it behind).

use std::io::{self, Write as _};
use std::path::{Path, PathBuf};

/// The MPU-9250's accelerometer at ±2 g: 16384 counts per g, m/s² per count.
pub const MPU9250_2G_SCALE_MPS2_PER_COUNT: f64 = 9.806_65 / 16_384.0;

/// The scale file's name.
pub const SCALE_FILE: &str = "in_accel_scale";
/// The raw files' names, x, y, z.
pub const RAW_FILES: [&str; 3] = ["in_accel_x_raw", "in_accel_y_raw", "in_accel_z_raw"];

/// Why an IIO file could not be used. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum IioError {
    /// The file could not be read (missing, permission, the device gone).
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The file's text is not the number it should hold.
    #[error("{}: {reason}: {text:?}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The text read (trimmed, at most 64 characters).
        text: String,
        /// What was wrong.
        reason: &'static str,
    },
}

fn read_text(path: &Path) -> Result<String, IioError> {
    std::fs::read_to_string(path).map_err(|source| IioError::Read {
        path: path.to_owned(),
        source,
    })
}

fn parse_error(path: &Path, text: &str, reason: &'static str) -> IioError {
    IioError::Parse {
        path: path.to_owned(),
        text: text.chars().take(64).collect(),
        reason,
    }
}

/// Reads one raw value: a signed integer count.
pub fn read_counts(path: &Path) -> Result<i64, IioError> {
    let text = read_text(path)?;
    let t = text.trim();
    t.parse()
        .map_err(|_| parse_error(path, t, "not an integer count"))
}

/// Reads a scale: a finite number > 0.
pub fn read_scale(path: &Path) -> Result<f64, IioError> {
    let text = read_text(path)?;
    let t = text.trim();
    let value: f64 = t
        .parse()
        .map_err(|_| parse_error(path, t, "not a number"))?;
    if !(value.is_finite() && value > 0.0) {
        return Err(parse_error(path, t, "not a finite scale > 0"));
    }
    Ok(value)
}

/// An IIO accelerometer: the three raw files and the scale read at open.
#[derive(Debug, Clone)]
pub struct IioAccel {
    raw: [PathBuf; 3],
    scale_mps2_per_count: f64,
}

impl IioAccel {
    /// Opens the device folder `dir`: reads `in_accel_scale` (an error naming it if it is
    /// missing or not a finite number > 0). The raw files are read by [`IioAccel::read_mps2`].
    pub fn open(dir: &Path) -> Result<Self, IioError> {
        let scale_mps2_per_count = read_scale(&dir.join(SCALE_FILE))?;
        Ok(Self {
            raw: RAW_FILES.map(|f| dir.join(f)),
            scale_mps2_per_count,
        })
    }

    /// The scale read at open, m/s² per count.
    pub fn scale_mps2_per_count(&self) -> f64 {
        self.scale_mps2_per_count
    }

    /// Reads the three raw files: the specific force, sensor frame, m/s².
    pub fn read_mps2(&self) -> Result<[f64; 3], IioError> {
        let mut out = [0.0; 3];
        for (value, path) in out.iter_mut().zip(&self.raw) {
            *value = read_counts(path)? as f64 * self.scale_mps2_per_count;
        }
        Ok(out)
    }
}

/// The raw count of a specific force: `f / scale` rounded, saturated to the i16 range (NaN → 0).
pub fn counts(f_mps2: f64, scale_mps2_per_count: f64) -> i16 {
    let c = (f_mps2 / scale_mps2_per_count).round();
    if c.is_nan() {
        0
    } else {
        c.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    }
}

/// A simulated IIO accelerometer folder that `rig plant` owns: created empty in `/dev/shm`
/// (else the system's temporary directory), scale written once, raw files replaced atomically at each sample, the
/// folder removed on drop.
#[derive(Debug)]
pub struct IioAccelFolder {
    dir: PathBuf,
    raw: [PathBuf; 3],
    tmp: [PathBuf; 3],
    scale_mps2_per_count: f64,
    text: Vec<u8>,
}

impl IioAccelFolder {
    /// Creates a fresh folder (`rig-imu1-PID-N` in `/dev/shm` or the temporary directory) with the scale
    /// file and zero counts in the raw files.
    pub fn create(scale_mps2_per_count: f64) -> io::Result<Self> {
        let dir = fresh_dir()?;
        let mut folder = Self {
            raw: RAW_FILES.map(|f| dir.join(f)),
            tmp: RAW_FILES.map(|f| dir.join(format!(".{f}.tmp"))),
            dir,
            scale_mps2_per_count,
            text: Vec::with_capacity(16),
        };
        std::fs::write(
            folder.dir.join(SCALE_FILE),
            // The shortest text that reads back as the same f64: the reader's scale is the
            // writer's, so a count read back is within half a count of the value written.
            format!("{scale_mps2_per_count}\n"),
        )?;
        folder.write_counts([0; 3])?;
        Ok(folder)
    }

    /// The folder (the devices file's `[imu1] path`).
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Writes one sample: the three raw counts of `specific_force_mps2`, each file replaced
    /// atomically.
    pub fn write_mps2(&mut self, specific_force_mps2: [f64; 3]) -> io::Result<()> {
        let c = specific_force_mps2.map(|f| counts(f, self.scale_mps2_per_count));
        self.write_counts(c)
    }

    fn write_counts(&mut self, c: [i16; 3]) -> io::Result<()> {
        for (i, count) in c.iter().enumerate() {
            self.text.clear();
            writeln!(self.text, "{count}")?;
            std::fs::write(&self.tmp[i], &self.text)?;
            std::fs::rename(&self.tmp[i], &self.raw[i])?;
        }
        Ok(())
    }
}

impl Drop for IioAccelFolder {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Where the folder goes: `/dev/shm` (tmpfs: an atomic replace costs ~16 µs there against
/// ~300 µs on an ext4 `/tmp`, and it is in `rig plant`'s real-time tick) when it is a directory
/// we can create in, else the system's temporary directory.
fn fresh_dir() -> io::Result<PathBuf> {
    let shm = Path::new("/dev/shm");
    if shm.is_dir()
        && let Ok(dir) = fresh_dir_in(shm)
    {
        return Ok(dir);
    }
    fresh_dir_in(&std::env::temp_dir())
}

fn fresh_dir_in(base: &Path) -> io::Result<PathBuf> {
    let pid = std::process::id();
    for n in 0..1000 {
        let dir = base.join(format!("rig-imu1-{pid}-{n}"));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::other(format!(
        "no free rig-imu1-{pid}-N folder in {}",
        base.display()
    )))
}

#[cfg(test)]
mod tests;
