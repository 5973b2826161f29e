//! The search box of the inverse calibration and its space-filling designs.
//!
//! The experiment's `sweep.parameters` set the box: each listed parameter's
//! smallest and largest value are its bounds; a parameter listed with one
//! value, or not listed, is held (at that value, or the base scene's).
//! A free parameter whose bounds are positive and span a factor of 4 or more
//! is searched in ln x (γn over a decade is one coordinate step per factor,
//! not crowded at its low end); the others in x. Designs live in the unit
//! cube of those coordinates.

use crate::calibrate::experiment::{Experiment, PARAMETERS};
use crate::error::{Error, Result};
use crate::rng::SplitMix64;

/// The free parameters, their bounds and coordinates, and the held values.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchBox {
    /// Indices into [`PARAMETERS`] of the free parameters, in table order.
    pub free: Vec<usize>,
    /// Lower and upper bound of each free parameter.
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// Whether each free parameter is searched in ln x.
    pub log: Vec<bool>,
    /// All four values; the free ones are overwritten by each point.
    pub held: [f64; 4],
}

impl SearchBox {
    /// The box of an experiment; refuses an empty box and one in which
    /// μs < μk is possible (the law's own constraint), naming the bounds.
    pub fn of(exp: &Experiment) -> Result<SearchBox> {
        let mut held = exp.base_values()?;
        let (mut free, mut lo, mut hi, mut log) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (k, name) in PARAMETERS.iter().enumerate() {
            let Some(levels) = exp.sweep.parameters.get(*name) else {
                continue;
            };
            let a = levels.iter().copied().fold(f64::INFINITY, f64::min);
            let b = levels.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if b > a {
                free.push(k);
                lo.push(a);
                hi.push(b);
                log.push(a > 0.0 && b / a >= 4.0);
            } else {
                held[k] = a;
            }
        }
        if free.is_empty() {
            return Err(Error::input(
                "sweep.parameters",
                "(no parameter with two distinct values)",
                "the inverse calibration searches the parameters listed with two or more values; list at least one as [min, max]",
            ));
        }
        let b = SearchBox {
            free,
            lo,
            hi,
            log,
            held,
        };
        let (_, k_hi) = b.bounds(1);
        let (s_lo, _) = b.bounds(2);
        if s_lo < k_hi {
            return Err(Error::input(
                "sweep.parameters.mu_s",
                format!("lowest {s_lo} below the highest mu_k {k_hi}"),
                "the law needs mu_s >= mu_k at every point of the box: make the lowest mu_s at least the highest mu_k",
            ));
        }
        Ok(b)
    }

    /// Number of free parameters.
    pub fn dim(&self) -> usize {
        self.free.len()
    }

    /// Bounds of parameter `k` (index into PARAMETERS): the box's if free,
    /// else its held value twice.
    pub fn bounds(&self, k: usize) -> (f64, f64) {
        match self.free.iter().position(|&f| f == k) {
            Some(i) => (self.lo[i], self.hi[i]),
            None => (self.held[k], self.held[k]),
        }
    }

    /// The names of the free parameters.
    pub fn names(&self) -> Vec<&'static str> {
        self.free.iter().map(|&k| PARAMETERS[k]).collect()
    }

    /// Free parameter i's value at unit coordinate u ∈ [0, 1].
    pub fn value(&self, i: usize, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log[i] {
            (self.lo[i].ln() + u * (self.hi[i] / self.lo[i]).ln()).exp()
        } else {
            self.lo[i] + u * (self.hi[i] - self.lo[i])
        }
    }

    /// Free parameter i's unit coordinate of value x.
    pub fn unit(&self, i: usize, x: f64) -> f64 {
        if self.log[i] {
            (x / self.lo[i]).ln() / (self.hi[i] / self.lo[i]).ln()
        } else {
            (x - self.lo[i]) / (self.hi[i] - self.lo[i])
        }
    }

    /// The four parameter values of a unit-cube point.
    pub fn values(&self, u: &[f64]) -> [f64; 4] {
        let mut v = self.held;
        for (i, &k) in self.free.iter().enumerate() {
            v[k] = self.value(i, u[i]);
        }
        v
    }

    /// The unit-cube point of four parameter values.
    pub fn point(&self, values: &[f64; 4]) -> Vec<f64> {
        self.free
            .iter()
            .enumerate()
            .map(|(i, &k)| self.unit(i, values[k]))
            .collect()
    }
}

/// A maximin Latin hypercube of `n` points in `d` dimensions: of 200 random
/// Latin hypercubes drawn from `seed`, the one whose closest pair is
/// farthest apart (Morris & Mitchell 1995). Points sit at the centres of
/// their strata, so that the design never touches the box's faces.
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    let mut best: Option<(f64, Vec<Vec<f64>>)> = None;
    for _ in 0..200 {
        let mut columns = Vec::with_capacity(d);
        for _ in 0..d {
            let mut strata: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                strata.swap(i, j);
            }
            columns.push(strata);
        }
        let design: Vec<Vec<f64>> = (0..n)
            .map(|s| columns.iter().map(|c| (c[s] as f64 + 0.5) / n as f64).collect())
            .collect();
        let closest = min_distance(&design);
        if best.as_ref().is_none_or(|(b, _)| closest > *b) {
            best = Some((closest, design));
        }
    }
    best.map(|(_, d)| d).unwrap_or_default()
}

fn min_distance(points: &[Vec<f64>]) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..points.len() {
        for j in 0..i {
            m = m.min(distance(&points[i], &points[j]));
        }
    }
    m
}

/// Euclidean distance of two unit-cube points.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

/// The first `n` points of the Halton sequence in `d ≤ 8` dimensions
/// (bases 2, 3, 5, …), skipping the origin: a quasi-random cover of the
/// cube on which the surrogate is scanned.
pub fn halton(n: usize, d: usize) -> Vec<Vec<f64>> {
    const PRIMES: [u64; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
    (1..=n as u64)
        .map(|i| {
            PRIMES[..d]
                .iter()
                .map(|&b| {
                    let (mut f, mut r, mut k) = (1.0, 0.0, i);
                    while k > 0 {
                        f /= b as f64;
                        r += f * (k % b) as f64;
                        k /= b;
                    }
                    r
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_fills_every_stratum_once() {
        let d = latin_hypercube(10, 3, 5);
        assert_eq!(d.len(), 10);
        for k in 0..3 {
            let mut strata: Vec<usize> = d.iter().map(|p| (p[k] * 10.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
        assert_eq!(d, latin_hypercube(10, 3, 5), "deterministic given the seed");
    }

    #[test]
    fn coordinates_round_trip_and_log_axes() {
        let b = SearchBox {
            free: vec![0, 1],
            lo: vec![1e6, 0.1],
            hi: vec![1e7, 0.4],
            log: vec![true, false],
            held: [3e6, 0.3, 0.4, 0.05],
        };
        let v = b.values(&[0.5, 0.5]);
        assert!((v[0] - 10f64.powf(6.5)).abs() < 1e-3 && (v[1] - 0.25).abs() < 1e-15);
        assert_eq!(v[2], 0.4);
        let u = b.point(&v);
        assert!((u[0] - 0.5).abs() < 1e-12 && (u[1] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn halton_is_in_the_cube_and_spread() {
        let h = halton(1000, 4);
        assert!(h.iter().flatten().all(|&x| x > 0.0 && x < 1.0));
        // Every octant of the first three coordinates is visited.
        let mut seen = [false; 8];
        for p in &h {
            let o = (p[0] > 0.5) as usize + 2 * (p[1] > 0.5) as usize + 4 * (p[2] > 0.5) as usize;
            seen[o] = true;
        }
        assert!(seen.iter().all(|s| *s));
    }
}
