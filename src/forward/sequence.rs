//! Quasi-random (low-discrepancy) points in the unit cube `[0, 1)^d`, for the forward method's
//! `--sequence` and the boundary sweep's Sobol seeds (`[rays] seeds = "sobol"`).
//!
//! - Sobol ([`sobol_point`]): Owen-scrambled, from the `sobol_burley` crate's parts (Joe and
//!   Kuo's direction numbers, Burley's hash-based Owen scramble of the values and of the index).
//!   The seed chooses the scramble, so two seeds give two statistically independent sequences;
//!   every seed is scrambled (there is no unscrambled seed). Each 1-D projection of any aligned
//!   block of `2^k` consecutive points (the first `2^k` among them) puts exactly one point in
//!   each interval `[j/2^k, (j+1)/2^k)`, `k ≤ 16`. The values keep all 32 bits of the scrambled
//!   integer (`sobol_burley::sample` rounds the same integer to an `f32`'s 23 bits; the two
//!   agree to those bits). At most [`SOBOL_MAX_POINTS`] = 2^16 points in at most
//!   [`SOBOL_MAX_DIMENSIONS`] = 256 dimensions.
//! - Halton ([`Halton`]): the radical inverse of the index in the k-th prime base per
//!   dimension, with each digit position's digits permuted by a random permutation drawn from
//!   the seed (random digit permutation), so that the high dimensions of plain Halton, whose
//!   consecutive bases correlate, are decorrelated. The first `b^k` points put exactly one
//!   point in each interval `[j/b^k, (j+1)/b^k)` of dimension base `b`.
//! - [`unscrambled_sobol`]: the plain sequence (dimension 1 is the van der Corput sequence),
//!   for reference and tests.

use super::splitmix64;
use crate::error::{Error, Result};

/// Most points of a Sobol sequence (`sobol_burley`'s sequence length, 2^16).
pub const SOBOL_MAX_POINTS: usize = 1 << 16;

/// Most dimensions (actuators) of a Sobol sequence (`sobol_burley`'s direction numbers).
pub const SOBOL_MAX_DIMENSIONS: usize = sobol_burley::NUM_DIMENSIONS as usize;

/// How the input vectors of `forward --samples` are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sequence {
    /// Uniform pseudo-random vectors (splitmix64 from the seed).
    #[default]
    Random,
    /// The Owen-scrambled Sobol sequence of the seed ([`sobol_point`]).
    Sobol,
    /// The Halton sequence with random digit permutations drawn from the seed ([`Halton`]).
    Halton,
}

impl Sequence {
    /// The name used on the command line and in `summary.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            Sequence::Random => "random",
            Sequence::Sobol => "sobol",
            Sequence::Halton => "halton",
        }
    }
}

impl std::str::FromStr for Sequence {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "random" => Ok(Sequence::Random),
            "sobol" => Ok(Sequence::Sobol),
            "halton" => Ok(Sequence::Halton),
            _ => Err(Error::Usage(format!(
                "--sequence must be random, sobol or halton, got `{s}`"
            ))),
        }
    }
}

/// The 32-bit seed of `sobol_burley` for a 64-bit seed: the seed itself below 2^32, else its
/// two halves xor-ed.
fn seed32(seed: u64) -> u32 {
    (seed ^ (seed >> 32)) as u32
}

/// The Owen-scrambled Sobol point `index` (< 2^16) of `seed`, dimensions `0..out.len()`
/// (≤ 256), each in `[0, 1)`. The same scramble and index shuffle as `sobol_burley::sample`
/// at 32 bits instead of 23.
pub fn sobol_point(index: u32, seed: u64, out: &mut [f64]) {
    use sobol_burley::parts::{hash, owen_scramble_rev, sobol_rev};
    debug_assert!((index as usize) < SOBOL_MAX_POINTS);
    debug_assert!(out.len() <= SOBOL_MAX_DIMENSIONS);
    let seed = seed32(seed);
    // The index shuffle (an Owen scramble of the index's reversed bits): keeps every aligned
    // block of 2^k indices an aligned block, so the first 2^k points stay a (t, k, d)-net.
    let index_rev = owen_scramble_rev(index.reverse_bits(), hash(seed ^ 0x79c6_8e4a));
    let seed_mix = seed.wrapping_mul(0x9c8f_2d3b);
    for (d, x) in out.iter_mut().enumerate() {
        let d = d as u32;
        let sobol = sobol_rev(index_rev, d);
        let scramble = (d >> 2)
            ^ seed_mix
            ^ [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8][d as usize & 0b11];
        let n = owen_scramble_rev(sobol, hash(scramble)).reverse_bits();
        *x = n as f64 / 4_294_967_296.0;
    }
}

/// The unscrambled Sobol point `index` (< 2^16), dimensions `0..out.len()` (≤ 256): point 0 is
/// the origin; dimension 0 is the van der Corput sequence in base 2.
pub fn unscrambled_sobol(index: u32, out: &mut [f64]) {
    for (d, x) in out.iter_mut().enumerate() {
        let n = sobol_burley::parts::sobol_rev(index.reverse_bits(), d as u32).reverse_bits();
        *x = n as f64 / 4_294_967_296.0;
    }
}

/// The first `n` primes.
fn primes(n: usize) -> Vec<u64> {
    let mut p: Vec<u64> = Vec::with_capacity(n);
    let mut c = 2u64;
    while p.len() < n {
        if p.iter()
            .take_while(|&&q| q * q <= c)
            .all(|&q| !c.is_multiple_of(q))
        {
            p.push(c);
        }
        c += 1;
    }
    p
}

/// The Halton sequence in `d` dimensions (bases 2, 3, 5, 7, …) with random digit permutations
/// drawn from a seed: digit j (j = 1, 2, …) of the radical inverse in base b is replaced by
/// π_{j}(digit), π_j a permutation of `0..b` of its own for each dimension and digit position.
/// Each dimension keeps `D` digits, the most with `b^D ≤ 2^53`, so that the value
/// `Σ_j π_j(digit_j) b^{D−j} / b^D` is exact in an `f64` and below 1.
#[derive(Debug, Clone)]
pub struct Halton {
    /// Per dimension: base, digits kept, b^D and the permutations (D × b, digit position
    /// major).
    dims: Vec<(u64, usize, u64, Vec<u64>)>,
}

impl Halton {
    /// The scrambled Halton sequence of `seed` in `d` dimensions.
    pub fn new(d: usize, seed: u64) -> Self {
        let dims = primes(d)
            .into_iter()
            .enumerate()
            .map(|(k, b)| {
                let mut digits = 0usize;
                let mut scale = 1u64;
                while scale <= (1u64 << 53) / b {
                    scale *= b;
                    digits += 1;
                }
                // One stream per dimension, mixed from the seed and the dimension.
                let mut state = seed ^ (k as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
                splitmix64(&mut state);
                let mut perms = Vec::with_capacity(digits * b as usize);
                for _ in 0..digits {
                    let mut p: Vec<u64> = (0..b).collect();
                    // Fisher–Yates.
                    for i in (1..p.len()).rev() {
                        let j = (splitmix64(&mut state) % (i as u64 + 1)) as usize;
                        p.swap(i, j);
                    }
                    perms.extend(p);
                }
                (b, digits, scale, perms)
            })
            .collect();
        Halton { dims }
    }

    /// Dimensions.
    pub fn dimensions(&self) -> usize {
        self.dims.len()
    }

    /// Point `index`, each coordinate in `[0, 1)`.
    pub fn point(&self, index: u64, out: &mut [f64]) {
        for (x, (b, digits, scale, perms)) in out.iter_mut().zip(&self.dims) {
            let (b, mut i) = (*b, index);
            let mut n = 0u64;
            for j in 0..*digits {
                let digit = i % b;
                i /= b;
                n = n * b + perms[j * b as usize + digit as usize];
            }
            *x = n as f64 / *scale as f64;
        }
    }
}

/// The first `count` points of `sequence` ([`Sequence::Sobol`] or [`Sequence::Halton`]) of
/// `seed` in `d` dimensions, row-major `(count, d)`. Errors name the limit that is exceeded.
pub fn unit_points(sequence: Sequence, count: usize, d: usize, seed: u64) -> Result<Vec<f64>> {
    let mut u = vec![0.0; count * d];
    match sequence {
        Sequence::Sobol => {
            if count > SOBOL_MAX_POINTS {
                return Err(Error::InvalidArgument(format!(
                    "the Sobol sequence has at most {SOBOL_MAX_POINTS} points (2^16), asked for {count}: use fewer samples or --sequence halton"
                )));
            }
            if d > SOBOL_MAX_DIMENSIONS {
                return Err(Error::InvalidArgument(format!(
                    "the Sobol sequence has at most {SOBOL_MAX_DIMENSIONS} dimensions, the model has {d} inputs"
                )));
            }
            for (i, row) in u.chunks_exact_mut(d.max(1)).enumerate() {
                sobol_point(i as u32, seed, row);
            }
        }
        Sequence::Halton => {
            let h = Halton::new(d, seed);
            for (i, row) in u.chunks_exact_mut(d.max(1)).enumerate() {
                h.point(i as u64, row);
            }
        }
        Sequence::Random => {
            return Err(Error::internal(
                "unit_points of the random sequence",
                "a quasi-random sequence (the random samples are drawn by forward::plan)",
            ));
        }
    }
    Ok(u)
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_scenario_layer_knows_the_sequence_limits() {
        assert_eq!(super::SOBOL_MAX_POINTS, crate::scenario::MAX_SEED_COUNT);
        assert_eq!(
            super::SOBOL_MAX_DIMENSIONS,
            crate::scenario::MAX_SOBOL_ACTUATORS
        );
    }

    use super::*;

    #[test]
    fn sobol_agrees_with_the_crates_sampler_to_its_bits() {
        for seed in [0u64, 1, 7, 123_456] {
            for i in [0u32, 1, 2, 3, 100, 65_535] {
                let mut x = [0.0; 9];
                sobol_point(i, seed, &mut x);
                for (d, &v) in x.iter().enumerate() {
                    let f = sobol_burley::sample(i, d as u32, seed as u32);
                    let truncated = (v * (1u64 << 23) as f64).floor() / (1u64 << 23) as f64;
                    assert_eq!(truncated as f32, f, "seed {seed} index {i} dimension {d}");
                }
            }
        }
    }

    #[test]
    fn halton_first_four_points_fill_the_quarters() {
        // Unpermuted, dimension 1 (base 2) would be 0, 1/2, 1/4, 3/4; the digit permutations
        // map those to other binary fractions with the same distinct two leading digits.
        let h = Halton::new(2, 5);
        let mut x = [0.0; 2];
        let mut quarters = [0; 4];
        for i in 0..4 {
            h.point(i, &mut x);
            quarters[(x[0] * 4.0) as usize] += 1;
        }
        assert_eq!(quarters, [1, 1, 1, 1]);
    }

    #[test]
    fn primes_are_primes() {
        assert_eq!(primes(10), vec![2, 3, 5, 7, 11, 13, 17, 19, 23, 29]);
    }
}
