//! A sweep's specification: the `[sweep]` table of a scenario file, the varied values of each
//! sample, and the sample's scenario.

use std::path::{Path, PathBuf};

use quadsim::scenario::{from_table, parse, Scenario, ScenarioError};
use serde::Deserialize;

/// One varied value.
#[derive(Debug, Clone, PartialEq)]
pub struct Variation {
    /// Dotted key path into the scenario ("vehicle.mass", "initial.position[2]").
    pub key: String,
    /// How its values are drawn.
    pub dist: Dist,
}

/// A distribution of one value.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Uniform on [low, high].
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Normal, truncated to [low, high] by redrawing.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// The listed values, one grid axis.
    Grid(Vec<f64>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepT {
    samples: Option<usize>,
    seed: Option<u64>,
    #[serde(default)]
    vary: Vec<VaryT>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VaryT {
    key: String,
    uniform: Option<[f64; 2]>,
    normal: Option<NormalT>,
    grid: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NormalT {
    mean: f64,
    sd: f64,
    low: Option<f64>,
    high: Option<f64>,
}

/// A loaded sweep: the base scenario file and its variations.
#[derive(Debug, Clone)]
pub struct Sweep {
    path: PathBuf,
    text: String,
    base: toml::Table,
    /// Default sample count.
    pub samples: usize,
    /// Default seed.
    pub seed: u64,
    /// The variations.
    pub vary: Vec<Variation>,
}

fn err(path: &Path, key: Option<&str>, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        file: path.to_path_buf(),
        line: None,
        key: key.map(str::to_string),
        message: message.into(),
    }
}

impl Sweep {
    /// Reads a scenario with a `[sweep]` table; checks every variation against the base
    /// scenario (the key exists and holds a number) and the base scenario itself.
    pub fn load(path: &Path) -> Result<Sweep, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(path, None, format!("cannot read: {e}")))?;
        // Validate the base scenario first: its errors carry line numbers.
        parse(&text, path)?;
        let mut base: toml::Table =
            toml::from_str(&text).map_err(|e| err(path, None, e.message().to_string()))?;
        let Some(sweep) = base.remove("sweep") else {
            return Err(err(
                path,
                Some("sweep"),
                "a sweep needs a [sweep] table with [[sweep.vary]] entries",
            ));
        };
        let s: SweepT = sweep.try_into().map_err(|e: toml::de::Error| {
            err(path, Some("sweep"), e.message().trim().to_string())
        })?;
        let mut vary = Vec::new();
        for v in s.vary {
            let key = v.key.clone();
            let dist = match (v.uniform, v.normal, v.grid) {
                (Some([low, high]), None, None) if low.is_finite() && high.is_finite() && low <= high => Dist::Uniform { low, high },
                (None, Some(n), None) => {
                    let (low, high) = (n.low.unwrap_or(f64::NEG_INFINITY), n.high.unwrap_or(f64::INFINITY));
                    if !(n.mean.is_finite() && n.sd.is_finite() && n.sd >= 0.0 && low <= high && n.mean.max(low).min(high).is_finite()) {
                        return Err(err(path, Some(&key), "normal needs a finite mean, sd ≥ 0 and low ≤ high"));
                    }
                    Dist::Normal { mean: n.mean, sd: n.sd, low, high }
                }
                (None, None, Some(g)) if !g.is_empty() && g.iter().all(|x| x.is_finite()) => Dist::Grid(g),
                _ => {
                    return Err(err(
                        path,
                        Some(&key),
                        "give exactly one of uniform = [low, high], normal = { mean, sd, low, high } or grid = [values]",
                    ))
                }
            };
            let mut probe = base.clone();
            set_number(&mut probe, &key, 0.0).map_err(|m| err(path, Some(&key), m))?;
            vary.push(Variation { key, dist });
        }
        if vary.is_empty() {
            return Err(err(
                path,
                Some("sweep.vary"),
                "nothing to vary: add [[sweep.vary]] entries",
            ));
        }
        Ok(Sweep {
            path: path.to_path_buf(),
            text,
            base,
            samples: s.samples.unwrap_or(100),
            seed: s.seed.unwrap_or(1),
            vary,
        })
    }

    /// Number of grid points (1 without grids).
    pub fn grid_points(&self) -> usize {
        self.vary
            .iter()
            .map(|v| match &v.dist {
                Dist::Grid(g) => g.len(),
                _ => 1,
            })
            .product()
    }

    /// The varied values of sample `i` under `seed`, in the order of `vary`.
    pub fn values(&self, seed: u64, i: u64) -> Vec<f64> {
        let mut rng =
            SplitMix64::new(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03);
        // Grid index: the last grid varies fastest.
        let mut rest = i as usize % self.grid_points();
        let sizes: Vec<usize> = self
            .vary
            .iter()
            .map(|v| {
                if let Dist::Grid(g) = &v.dist {
                    g.len()
                } else {
                    1
                }
            })
            .collect();
        let mut idx = vec![0; sizes.len()];
        for k in (0..sizes.len()).rev() {
            idx[k] = rest % sizes[k];
            rest /= sizes[k];
        }
        self.vary
            .iter()
            .enumerate()
            .map(|(k, v)| match &v.dist {
                Dist::Uniform { low, high } => low + (high - low) * rng.next_f64(),
                Dist::Normal {
                    mean,
                    sd,
                    low,
                    high,
                } => {
                    for _ in 0..10_000 {
                        let x = mean + sd * rng.normal();
                        if x >= *low && x <= *high {
                            return x;
                        }
                    }
                    mean.clamp(*low, *high)
                }
                Dist::Grid(g) => g[idx[k]],
            })
            .collect()
    }

    /// The validated scenario of sample `i`.
    pub fn scenario(&self, values: &[f64]) -> Result<Scenario, ScenarioError> {
        let mut t = self.base.clone();
        for (v, x) in self.vary.iter().zip(values) {
            set_number(&mut t, &v.key, *x).map_err(|m| err(&self.path, Some(&v.key), m))?;
        }
        from_table(t, &self.text, &self.path)
    }
}

/// Sets the number at dotted `key` (with `[i]` indices) in `t`.
fn set_number(t: &mut toml::Table, key: &str, x: f64) -> Result<(), String> {
    let mut parts: Vec<(String, Vec<usize>)> = Vec::new();
    for seg in key.split('.') {
        let mut it = seg.split('[');
        let name = it.next().unwrap_or("").to_string();
        let mut idx = Vec::new();
        for i in it {
            let n = i
                .trim_end_matches(']')
                .parse::<usize>()
                .map_err(|_| format!("bad index in '{seg}'"))?;
            idx.push(n);
        }
        parts.push((name, idx));
    }
    let mut cur: &mut toml::Value = t
        .get_mut(&parts[0].0)
        .ok_or_else(|| format!("the scenario has no '{}'", parts[0].0))?;
    for (depth, (name, idx)) in parts.iter().enumerate() {
        if depth > 0 {
            cur = cur
                .as_table_mut()
                .and_then(|t| t.get_mut(name))
                .ok_or_else(|| {
                    format!("the scenario has no '{name}' here (give the key in the file first)")
                })?;
        }
        for &i in idx {
            cur = cur
                .as_array_mut()
                .and_then(|a| a.get_mut(i))
                .ok_or_else(|| format!("'{name}' has no element {i}"))?;
        }
    }
    match cur {
        toml::Value::Float(_) | toml::Value::Integer(_) => {
            *cur = toml::Value::Float(x);
            Ok(())
        }
        _ => Err("the value there is not a number".into()),
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): a small, fast, well-mixed generator, enough for
/// sampling parameters, and hand-written so that a seed gives the same values on every platform
/// and version (a rand-crate upgrade could change its streams).
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform on [0, 1).
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64(); // (0, 1]
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_implementation() {
        // splitmix64.c (Vigna) from state 0: e220a8397b1dcdaf 6e789e6aa1b965f4 06c45d188009454f.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(r.next_u64(), 0x06c4_5d18_8009_454f);
    }

    #[test]
    fn uniform_and_normal_draws_have_the_right_moments() {
        let mut r = SplitMix64::new(42);
        let n = 200_000;
        let u: Vec<f64> = (0..n).map(|_| r.next_f64()).collect();
        let mean = u.iter().sum::<f64>() / n as f64;
        let var = u.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
        assert!(
            (mean - 0.5).abs() < 4.0 * (1.0f64 / 12.0 / n as f64).sqrt(),
            "{mean}"
        );
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "{var}");
        let g: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let m = g.iter().sum::<f64>() / n as f64;
        let v = g.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        assert!(
            m.abs() < 4.0 / (n as f64).sqrt() && (v - 1.0).abs() < 0.02,
            "{m} {v}"
        );
    }

    #[test]
    fn set_number_follows_keys_and_indices() {
        let mut t: toml::Table =
            toml::from_str("[a]\nb = 1.0\nc = [1, 2.0]\n[[w]]\np = [0.0, 1.0]\n").unwrap();
        set_number(&mut t, "a.b", 5.0).unwrap();
        set_number(&mut t, "a.c[0]", 7.0).unwrap();
        set_number(&mut t, "w[0].p[1]", 9.0).unwrap();
        assert_eq!(t["a"]["b"].as_float(), Some(5.0));
        assert_eq!(t["a"]["c"][0].as_float(), Some(7.0));
        assert_eq!(t["w"][0]["p"][1].as_float(), Some(9.0));
        assert!(set_number(&mut t, "a.zz", 1.0).is_err());
        assert!(set_number(&mut t, "a.c[5]", 1.0).is_err());
        assert!(
            set_number(&mut t, "a", 1.0).is_err(),
            "a table is not a number"
        );
    }
}
