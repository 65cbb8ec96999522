//! Monte Carlo draws: the values and seed of each run of a batch, from the scenario's validated
//! `[monte_carlo]` table ([`crate::scenario::monte_carlo`], where the table is documented).
//!
//! Every draw comes from a ChaCha8 stream keyed by the scenario's `seed`, the run index and
//! the key (its FNV-1a hash), nothing else. So a run's values do not depend on the thread
//! that runs it, on the shard it falls in, or on which other keys are drawn (adding a
//! distribution leaves the others' draws as they were: common random numbers across
//! variants). The run's own `seed` comes from the same construction with a reserved key.

pub use crate::scenario::monte_carlo::{Distribution, MonteCarlo};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, StandardNormal};
use toml_edit::Value;

/// Stream key reserved for a run's own seed (no scenario key starts with a NUL byte).
const SEED_KEY: &str = "\0seed";

/// FNV-1a, 64 bit: stable across platforms and Rust versions (a key's stream must not change).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The ChaCha8 stream of one (scenario seed, run, key).
fn stream(seed: u64, run: u64, key: &str) -> ChaCha8Rng {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    bytes[8..16].copy_from_slice(&run.to_le_bytes());
    bytes[16..24].copy_from_slice(&fnv1a(key.as_bytes()).to_le_bytes());
    bytes[24..].copy_from_slice(b"avsim-mc");
    ChaCha8Rng::from_seed(bytes)
}

/// The `seed` of run `run` of a scenario seeded `seed`. Kept below 2^63: TOML integers are
/// signed 64-bit.
pub fn run_seed(seed: u64, run: u64) -> u64 {
    stream(seed, run, SEED_KEY).next_u64() >> 1
}

impl Distribution {
    /// One draw from `rng`.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Value {
        match self {
            Distribution::Uniform { min, max } => {
                let u: f64 = rng.random();
                Value::from(min + (max - min) * u)
            }
            Distribution::Normal { mean, std } => {
                let z: f64 = StandardNormal.sample(rng);
                Value::from(mean + std * z)
            }
            Distribution::Lognormal { median, sigma } => {
                let z: f64 = StandardNormal.sample(rng);
                Value::from(median * (sigma * z).exp())
            }
            Distribution::Choice { values, cumulative } => {
                let total = cumulative.last().copied().unwrap_or(0.0);
                let u: f64 = rng.random::<f64>() * total;
                let i = cumulative
                    .iter()
                    .position(|c| u < *c)
                    .unwrap_or(values.len() - 1);
                values[i].clone()
            }
        }
    }

    /// Values worth trying on the scenario before a batch starts: the ends of a uniform, the
    /// centre of the unbounded ones, every choice.
    pub fn probes(&self) -> Vec<Value> {
        match self {
            Distribution::Uniform { min, max } => vec![Value::from(*min), Value::from(*max)],
            Distribution::Normal { mean, .. } => vec![Value::from(*mean)],
            Distribution::Lognormal { median, .. } => vec![Value::from(*median)],
            Distribution::Choice { values, .. } => values.clone(),
        }
    }
}

impl MonteCarlo {
    /// The values drawn for run `run` of a scenario seeded `seed`, in key order.
    pub fn draw(&self, seed: u64, run: u64) -> Vec<(String, Value)> {
        self.vary
            .iter()
            .map(|(key, d)| (key.clone(), d.sample(&mut stream(seed, run, key))))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn as_f64(v: &Value) -> f64 {
        v.as_float().unwrap()
    }

    fn mc(vary: Vec<(&str, Distribution)>) -> MonteCarlo {
        MonteCarlo {
            runs: None,
            vary_seed: true,
            vary: vary.into_iter().map(|(k, d)| (k.to_string(), d)).collect(),
        }
    }

    #[test]
    fn draws_depend_on_seed_run_and_key_only() {
        let n = Distribution::Normal {
            mean: 1.0,
            std: 0.1,
        };
        let u = Distribution::Uniform { min: 0.0, max: 2.0 };
        let one = mc(vec![("axes.pan.km", n.clone())]);
        let two = mc(vec![("axes.pan.km", n), ("latency.tau_s", u)]);
        for run in [0, 1, 199, 1 << 40] {
            // adding a key leaves the other's draw unchanged
            assert_eq!(
                as_f64(&one.draw(7, run)[0].1),
                as_f64(&two.draw(7, run)[0].1)
            );
            // same inputs, same draw
            assert_eq!(
                as_f64(&two.draw(7, run)[1].1),
                as_f64(&two.draw(7, run)[1].1)
            );
        }
        assert_ne!(as_f64(&one.draw(7, 0)[0].1), as_f64(&one.draw(7, 1)[0].1));
        assert_ne!(as_f64(&one.draw(7, 0)[0].1), as_f64(&one.draw(8, 0)[0].1));
        assert_ne!(run_seed(7, 0), run_seed(7, 1));
        assert!(run_seed(7, 0) < 1 << 63);
    }

    #[test]
    fn sample_moments_and_supports() {
        let count = 20_000u64;
        let draws = |d: &Distribution| -> Vec<f64> {
            (0..count)
                .map(|r| as_f64(&d.sample(&mut stream(1, r, "k"))))
                .collect()
        };
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let std = |v: &[f64]| {
            let m = mean(v);
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
        };
        let n = draws(&Distribution::Normal {
            mean: 2.0,
            std: 0.5,
        });
        assert!((mean(&n) - 2.0).abs() < 0.02 && (std(&n) - 0.5).abs() < 0.02);
        let u = draws(&Distribution::Uniform { min: 1.0, max: 3.0 });
        assert!(u.iter().all(|x| (1.0..3.0).contains(x)));
        assert!((mean(&u) - 2.0).abs() < 0.02);
        let l = draws(&Distribution::Lognormal {
            median: 0.1,
            sigma: 0.3,
        });
        let mut s = l.clone();
        s.sort_by(f64::total_cmp);
        assert!((s[s.len() / 2] - 0.1).abs() < 0.003);
        let logs: Vec<f64> = l.iter().map(|x| x.ln()).collect();
        assert!((std(&logs) - 0.3).abs() < 0.01);
    }

    #[test]
    fn choice_follows_the_weights() {
        let d = Distribution::Choice {
            values: vec![Value::from("a"), Value::from("b"), Value::from("c")],
            cumulative: vec![3.0, 3.0, 4.0], // b has weight 0
        };
        let mut counts = [0u32; 3];
        for r in 0..8000 {
            let v = d.sample(&mut stream(3, r, "law"));
            let i = ["a", "b", "c"]
                .iter()
                .position(|x| v.as_str() == Some(x))
                .unwrap();
            counts[i] += 1;
        }
        assert_eq!(counts[1], 0);
        let fa = counts[0] as f64 / 8000.0;
        assert!((fa - 0.75).abs() < 0.02, "{fa}");
    }
}
