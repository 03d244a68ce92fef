//! Deterministic random numbers: SplitMix64 for seeding and mixing, xoshiro256** for streams.
//! Every random number of a run derives from the scenario seed and an index through [`mix`],
//! never from the time or the thread.

use crate::model::NJ;
use crate::scenario::Perturbations;

/// SplitMix64 finaliser (Steele, Lea & Flood 2014).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Mix a seed and an index into a new seed (fixed function: stable across versions).
pub fn mix(seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ index)
}

/// FNV-1a (64 bit) of bytes: the one stable hash of the bench (seeds derived from names, the
/// sweep fingerprint); fixed function, stable across versions and machines.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Domain constant of the per-run seed (`run_seed = mix(mix(scenario seed, RUN_DOMAIN), run index)`).
pub const RUN_DOMAIN: u64 = 0x7275_6e5f_7365_6564; // "run_seed"

/// xoshiro256** (Blackman & Vigna).
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        let mut z = seed;
        let mut s = [0u64; 4];
        for x in &mut s {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            *x = splitmix64(z);
        }
        Rng { s }
    }

    pub fn next_u64(&mut self) -> u64 {
        let r = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        r
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [−b, b].
    pub fn symmetric(&mut self, b: f64) -> f64 {
        (2.0 * self.uniform() - 1.0) * b
    }

    /// Standard normal (Box–Muller, one value per call).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The random part of a run's perturbation.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// Joint offsets (degrees), per arm (kuka1, kuka2) and joint.
    pub dq_deg: [[f64; NJ]; 2],
    /// Box position offset (m).
    pub box_offset: [f64; 3],
    /// Box yaw offset (degrees).
    pub box_yaw_deg: f64,
}

/// Draw the random perturbation of a seed. Two independent streams: joints
/// (`mix(seed, 1)`: kuka1 joints 1–7, then kuka2) and box (`mix(seed, 2)`: x, y, z, yaw), so
/// enabling one never changes the other's values.
pub fn draw(p: &Perturbations, seed: u64) -> Draw {
    let mut jr = Rng::new(mix(seed, 1));
    let mut dq_deg = [[0.0; NJ]; 2];
    for arm in dq_deg.iter_mut() {
        for q in arm.iter_mut() {
            *q = if p.joint_normal_sigma_deg > 0.0 {
                let sigma = p.joint_normal_sigma_deg;
                let bound = p.joint_normal_bound_deg.unwrap_or(3.0 * sigma);
                loop {
                    let x = sigma * jr.normal();
                    if x.abs() <= bound {
                        break x;
                    }
                }
            } else {
                jr.symmetric(p.joint_uniform_deg)
            };
        }
    }
    let mut br = Rng::new(mix(seed, 2));
    let box_offset = [0, 1, 2].map(|i| br.symmetric(p.box_offset_uniform[i]));
    let box_yaw_deg = br.symmetric(p.box_yaw_uniform_deg);
    Draw {
        dq_deg,
        box_offset,
        box_yaw_deg,
    }
}
