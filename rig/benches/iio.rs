//! IMU 1 over Linux IIO: the cost of one poll (three raw files read and parsed, the receiver
//! thread's work per 100 Hz tick) and of one plant-side sample (three files written to a
//! temporary and renamed, `rig plant`'s work per IMU 1 sample in its real-time tick). Both on the
//! system's temporary directory (the file system `rig plant` uses).

use criterion::{Criterion, criterion_group, criterion_main};
use rig::devices::iio::{IioAccel, IioAccelFolder, MPU9250_2G_SCALE_MPS2_PER_COUNT};
use std::hint::black_box;

fn iio(c: &mut Criterion) {
    let mut folder = IioAccelFolder::create(MPU9250_2G_SCALE_MPS2_PER_COUNT).unwrap();
    folder.write_mps2([0.25, -0.2, 10.1]).unwrap();
    let accel = IioAccel::open(folder.path()).unwrap();
    c.bench_function("iio_read_three_axes", |b| {
        b.iter(|| black_box(accel.read_mps2().unwrap()))
    });
    let mut z = 9.8;
    c.bench_function("iio_write_three_axes_atomic", |b| {
        b.iter(|| {
            z += 1e-3;
            folder.write_mps2(black_box([0.25, -0.2, z])).unwrap()
        })
    });
}

criterion_group!(benches, iio);
criterion_main!(benches);
