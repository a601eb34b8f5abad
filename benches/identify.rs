//! One identification (Eq. 7, 8) of a 1.2 s, 1 kHz log: automatic start and
//! Levenberg–Marquardt, on a servo-like operator's response with 1 mrad white noise.

use criterion::{criterion_group, criterion_main, Criterion};
use flexslew::identify::{identify, IdentifySettings, ServoLog, TransferFunction};

fn log() -> ServoLog {
    let tf = TransferFunction {
        k: 2.19,
        n0: 10.0,
        d1: 2.23,
        d0: 21.9,
    };
    let n = 1201;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let u: Vec<f64> = t
        .iter()
        .map(|&t| {
            let s = (t / 0.9).min(1.0);
            -1.0212 + 1.3712 * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        })
        .collect();
    let mut y = tf.simulate(1e-3, &u).unwrap();
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for v in &mut y {
        // Uniform noise of 1 mrad standard deviation (xorshift64*).
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        let r = (x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        *v += 1e-3 * 3f64.sqrt() * (2.0 * r - 1.0);
    }
    ServoLog::new(t, u, y, "bench").unwrap()
}

fn bench(c: &mut Criterion) {
    let log = log();
    let s = IdentifySettings::default();
    c.bench_function("identify 1.2 s at 1 kHz", |b| {
        b.iter(|| identify(std::hint::black_box(&log), &s).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
