//! The joint sensors of the paper's testbed: incremental encoders
//! (12-bit counters, 4096 counts/rev by default), tachometers read through an A/D converter
//! (12 bits over ±10 rad/s by default) with seeded Gaussian noise, and the 100 Hz low-pass
//! implemented by Euler integration, y ← y + T·2π·f_c·(u − y).
//!
//! Everything here is deterministic: the noise comes from a small seeded generator
//! ([`NoiseSource`], xoshiro256** with Box–Muller), never from the operating system.

use std::f64::consts::PI;

/// Seeded Gaussian noise: xoshiro256** (Blackman and Vigna) seeded through splitmix64,
/// normal deviates by the Box–Muller transform (the second deviate of each pair is kept).
#[derive(Debug, Clone)]
pub struct NoiseSource {
    s: [u64; 4],
    spare: Option<f64>,
}

impl NoiseSource {
    /// A generator whose whole output sequence is fixed by `seed`.
    pub fn new(seed: u64) -> NoiseSource {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        NoiseSource {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform on the open interval (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal deviate.
    pub fn gaussian(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let phi = 2.0 * PI * self.uniform();
        self.spare = Some(r * phi.sin());
        r * phi.cos()
    }
}

/// An incremental encoder homed at a reference angle: it reads the reference plus a whole
/// number of counts, the nearest to the true angle (a mid-tread quantizer of step
/// 2π/counts_per_rev). `counts_per_rev = 0` turns quantization off (reads the true angle).
#[derive(Debug, Clone, Copy)]
pub struct Encoder {
    home: f64,
    step: f64,
}

impl Encoder {
    /// An encoder reset to read `home` (rad) exactly at the home pose.
    pub fn new(counts_per_rev: u32, home: f64) -> Encoder {
        let step = if counts_per_rev == 0 {
            0.0
        } else {
            2.0 * PI / counts_per_rev as f64
        };
        Encoder { home, step }
    }

    /// One count, rad (0 when quantization is off).
    pub fn step(&self) -> f64 {
        self.step
    }

    /// The counter value for a true angle (0 when quantization is off).
    pub fn count(&self, angle: f64) -> i64 {
        if self.step == 0.0 {
            0
        } else {
            ((angle - self.home) / self.step).round() as i64
        }
    }

    /// The angle reported for a true angle `angle`, rad.
    pub fn read(&self, angle: f64) -> f64 {
        if self.step == 0.0 {
            angle
        } else {
            self.home + self.count(angle) as f64 * self.step
        }
    }
}

/// A tachometer channel: true rate plus Gaussian noise, through a `bits`-bit A/D converter
/// over ±`range` (two's-complement codes −2^(bits−1) … 2^(bits−1) − 1, rounding to the
/// nearest code, clipping outside the range), then the Euler low-pass.
#[derive(Debug, Clone, Copy)]
pub struct Tachometer {
    lsb: f64,
    code_min: f64,
    code_max: f64,
    noise_std: f64,
    filter: Option<LowPass>,
}

impl Tachometer {
    /// `bits = 0` turns the A/D quantization off, `noise_std = 0` the noise, `filter = None`
    /// the low-pass (the PD law then sees the converter's output directly).
    pub fn new(bits: u32, range: f64, noise_std: f64, filter: Option<LowPass>) -> Tachometer {
        let (lsb, code_min, code_max) = if bits == 0 {
            (0.0, 0.0, 0.0)
        } else {
            let half = (1u64 << (bits - 1)) as f64;
            (range / half, -half, half - 1.0)
        };
        Tachometer {
            lsb,
            code_min,
            code_max,
            noise_std,
            filter,
        }
    }

    /// One least significant bit of the A/D, rad/s (0 when quantization is off).
    pub fn lsb(&self) -> f64 {
        self.lsb
    }

    /// The converter's output for an analog input `u`, rad/s.
    pub fn convert(&self, u: f64) -> f64 {
        if self.lsb == 0.0 {
            u
        } else {
            (u / self.lsb).round().clamp(self.code_min, self.code_max) * self.lsb
        }
    }

    /// Sample the channel at a true rate `rate`: noise, A/D, filter; returns the filtered
    /// value the servo uses.
    pub fn sample(&mut self, rate: f64, noise: &mut NoiseSource) -> f64 {
        let u = if self.noise_std > 0.0 {
            rate + self.noise_std * noise.gaussian()
        } else {
            rate
        };
        let v = self.convert(u);
        match &mut self.filter {
            Some(f) => f.update(v),
            None => v,
        }
    }
}

/// The paper's digital low-pass by Euler integration, y_k = y_{k−1} + a (u_k − y_{k−1}),
/// a = T·2π·f_c. Its transfer function is H(z) = a z / (z − (1 − a)); on the unit circle
/// |H|² = a² / (1 − 2(1 − a) cos ωT + (1 − a)²), so the −3 dB point is not f_c but
/// [`LowPass::corner_hz`] (172.3 Hz for f_c = 100 Hz at T = 1 ms; it tends to f_c as
/// a → 0). Stable for 0 < a < 2.
#[derive(Debug, Clone, Copy)]
pub struct LowPass {
    a: f64,
    y: f64,
}

impl LowPass {
    /// A filter with nominal corner `cutoff_hz` sampled every `dt` s, starting at output `y0`.
    /// Returns `None` unless 0 < dt·2π·cutoff < 2 (the Euler rule's stability range).
    pub fn new(cutoff_hz: f64, dt: f64, y0: f64) -> Option<LowPass> {
        let a = dt * 2.0 * PI * cutoff_hz;
        (a > 0.0 && a < 2.0).then_some(LowPass { a, y: y0 })
    }

    /// The gain a = T·2π·f_c.
    pub fn gain(&self) -> f64 {
        self.a
    }

    /// Filter one sample.
    pub fn update(&mut self, u: f64) -> f64 {
        self.y += self.a * (u - self.y);
        self.y
    }

    /// Exact magnitude of the discrete transfer function at `freq_hz` for sample time `dt`.
    pub fn magnitude(&self, freq_hz: f64, dt: f64) -> f64 {
        let c = (2.0 * PI * freq_hz * dt).cos();
        let b = 1.0 - self.a;
        self.a / (1.0 - 2.0 * b * c + b * b).sqrt()
    }

    /// The exact −3 dB frequency of the discrete filter, Hz: |H| = 1/√2 where
    /// cos ωT = (1 + (1 − a)² − 2a²) / (2(1 − a)). `None` if the gain never falls to 1/√2
    /// below the Nyquist frequency.
    pub fn corner_hz(&self, dt: f64) -> Option<f64> {
        let b = 1.0 - self.a;
        if b <= 0.0 {
            return None;
        }
        let c = (1.0 + b * b - 2.0 * self.a * self.a) / (2.0 * b);
        (-1.0..=1.0)
            .contains(&c)
            .then(|| c.acos() / (2.0 * PI * dt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_moments_and_determinism() {
        let mut g = NoiseSource::new(7);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = g.gaussian();
            s1 += z;
            s2 += z * z;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // Standard errors: mean 1/√n = 0.0022, variance √(2/n) = 0.0032; 5 of them.
        assert!(mean.abs() < 0.011, "mean {mean}");
        assert!((var - 1.0).abs() < 0.016, "variance {var}");
        let a: Vec<f64> = (0..5).map(|_| NoiseSource::new(3).gaussian()).collect();
        assert!(a.iter().all(|&x| x == a[0]));
        assert_ne!(
            NoiseSource::new(3).next_u64(),
            NoiseSource::new(4).next_u64()
        );
    }

    #[test]
    fn tach_converter_codes() {
        let t = Tachometer::new(12, 10.0, 0.0, None);
        assert_eq!(t.lsb(), 10.0 / 2048.0);
        assert_eq!(t.convert(100.0), 2047.0 * t.lsb());
        assert_eq!(t.convert(-100.0), -10.0);
        assert_eq!(t.convert(0.4 * t.lsb()), 0.0);
        assert_eq!(t.convert(0.6 * t.lsb()), t.lsb());
        let off = Tachometer::new(0, 10.0, 0.0, None);
        assert_eq!(off.convert(123.456), 123.456);
    }

    #[test]
    fn euler_filter_corner_formula() {
        // Continuous limit: for a small gain a the corner is f_c/√(1 − a) + O(a²)
        // (1 − cos ωT = a²/(2(1 − a))); at T = 1 µs, a = 6.3e-4, that is 100.031 Hz.
        let f = LowPass::new(100.0, 1e-6, 0.0).unwrap();
        let c = f.corner_hz(1e-6).unwrap();
        assert!((c - 100.0 / (1.0 - f.gain()).sqrt()).abs() < 1e-3, "{c}");
        let f = LowPass::new(100.0, 1e-3, 0.0).unwrap();
        let c = f.corner_hz(1e-3).unwrap();
        assert!((f.magnitude(c, 1e-3) - 0.5f64.sqrt()).abs() < 1e-12);
        assert!(LowPass::new(400.0, 1e-3, 0.0).is_none());
    }
}
